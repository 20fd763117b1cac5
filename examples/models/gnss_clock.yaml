# GNSS receiver clock: bias b and drift d (b' = d + w_b, d' = w_d), from the Allan-variance
# coefficients of a temperature-compensated crystal oscillator, in metres (times c).
name: gnss_clock
description: TCXO receiver clock, h0 = 2e-19, h_-2 = 2e-20
dt: 1.0
blocks:
  - name: clock
    type: gnss_clock
    h0: 2.0e-19
    h_minus2: 2.0e-20
    units: m
    sigma0_bias: 100.0       # m
    sigma0_drift: 1.0        # m/s
