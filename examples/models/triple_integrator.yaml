# Triple integrator (Table 4.5 row 4): x' = rate, rate' = accel, accel' = w.
name: triple_integrator
description: Position of a target manoeuvring with a random-walk acceleration
blocks:
  - name: target
    type: triple_integrator
    q: 0.01
    sigma0: 10.0
    sigma_rate0: 1.0
    sigma_accel0: 0.1
    units: m
