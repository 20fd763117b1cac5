# A custom block (explicit matrices): the harmonic resonator of Example 4.9 with
# omega_r = 2 rad/s, tau_d = 5 s, q = 0.3, written out, plus a measured position.
name: custom_resonator
description: Example 4.9 written as explicit F, G, Qc, H, R
blocks:
  - name: osc
    type: custom
    states: [pos, vel]
    units: [m, m/s]
    F: [[0.0, 1.0], [-4.04, -0.4]]
    G: [[0.0], [1.0]]
    Qc: [[0.3]]
    noises: [accel]
    H: [[1.0, 0.0]]
    R: [[0.01]]
    output_names: [pos_meas]
    initial_sigma: [1.0, 0.5]
