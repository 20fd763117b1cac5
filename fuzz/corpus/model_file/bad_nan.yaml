name: x
blocks:
  - name: a
    type: custom
    states: [s]
    F: [[.nan]]
    G: [[1]]
    Qc: [[1]]
