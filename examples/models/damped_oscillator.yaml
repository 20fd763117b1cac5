# The harmonic resonator of Examples 4.9 and 4.10: F = [[0, 1], [-(w_r^2 + 1/tau_d^2), -2/tau_d]],
# Q = diag(0, q). Steady state P = q tau_d / (4 (w_r^2 + tau_d^-2)) diag(1, w_r^2 + tau_d^-2).
name: damped_oscillator
description: Harmonic resonator driven by white acceleration noise (Example 4.9)
blocks:
  - name: resonator
    type: damped_oscillator
    omega_r: 2.0
    tau_d: 5.0
    q: 0.3
