name: gm_coupled
blocks:
  - name: accel
    type: gauss_markov1
    sigma: 0.01
    tau: 100
  - name: nav
    type: custom
    states: [v]
    F: [[0]]
    G: [[1]]
    Qc: [[1e-4]]
couplings:
  - {from: accel.x, to: nav.v, gain: 1.0}
