# Discrete-time AR(2) process in companion! form (eq. 4.75): y_k = 1.5 y_{k-1} - 0.7 y_{k-2} + w_k.
# AR processes are discrete-time: the model says time: discrete (one step = one sample).
name: ar
description: A stationary AR(3) sequence
time: discrete
dt: 1.0
blocks:
  - name: seq
    type: ar
    coefficients: [2.5, -0.7]
    sigma_w: 1.0
