# A stable model for scripts/run: a bank of correlated sensor errors.
# Three first-order Gauss-Markov biases, a second-order Gauss-Markov vibration, a coupling from
# one bias into another (eq. 4.81) and a measured output with a coloured and a white part.
name: gm_sensor_bank
description: Gauss-Markov sensor bank (every mode stable, so it has a steady state)
dt: 0.1
duration: 600
blocks:
  - name: bias_x
    type: gauss_markov
    sigma_mg: 0.5
    tau_s: 100.0
    units: m/s^2
  - name: bias_y
    type: gauss_markov
    sigma_mg: 0.5
    tau_s: 60.0
    units: m/s^2
  - name: bias_z
    type: gauss_markov
    sigma_mg: 1.0
    tau_min: 5.0
    units: m/s^2
  - name: vibration
    type: second_order_gauss_markov
    omega_n_hz: 2.0
    zeta: 0.2
    sigma: 0.002
    units: m/s^2
couplings:
  - {from: bias_x.x, to: bias_y.x, gain: 0.005}   # cross-axis leakage into y
outputs:
  - name: accel_y
    states: {bias_y.x: 1.0}
    add: [vibration.y]         # coloured measurement noise (eq. 4.87)
    R: 1.0e-8                  # white part, (m/s^2)^2/Hz
    units: m/s^2
