# Random constant: x' = 0, x(0) ~ N(0, sigma^2) (Table 4.1).
name: random_constant
description: A gyro turn-on bias of 1 deg/h, constant over a run
blocks:
  - name: bias
    type: random_constant
    sigma_deg_per_h: 1.0
    units: rad/s
