# Random walk (Wiener process): x' = w, E[w w] = q delta (Table 4.5 row 1).
name: random_walk
description: Gyro rate random walk of 0.01 deg/h/sqrt(h)
dt: 1.0
blocks:
  - name: drift
    type: random_walk
    q_deg_per_h_per_sqrt_h: 0.01
    sigma0_deg_per_h: 0.1
    units: rad/s
