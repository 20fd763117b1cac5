# The same process under its long name (alias of gauss_markov).
name: first_order_gauss_markov
description: Unit-variance exponentially correlated noise, tau = 1 s
blocks:
  - name: x
    type: first_order_gauss_markov
    sigma: 1.0
    tau: 1.0
