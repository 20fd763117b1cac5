name: custom2
description: a 2-state custom block
dt: 0.1
blocks:
  - name: osc
    type: custom
    states: [pos, vel]
    F: [[0, 1], [-4, -0.4]]
    G: [[0], [1]]
    Qc: [[0.3]]
    P0: [[1, 0], [0, 1]]
