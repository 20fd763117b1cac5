name: x
blocks:
  - name: a
    type: nonexistent
