# Random ramp / integrated random walk: x' = rate, rate' = w (Table 4.5 row 3).
name: random_ramp
description: A clock-like drift whose rate itself wanders
blocks:
  - name: ramp
    type: random_ramp
    q: 1.0e-6          # PSD driving the rate, (unit/s)^2/s
    sigma0: 1.0
    sigma_rate0: 0.01
    units: m
