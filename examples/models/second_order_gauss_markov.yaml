# Second-order Gauss-Markov / damped oscillator of Example 4.2:
# H(s) = (a s + b)/(s^2 + 2 zeta w_n s + w_n^2) on white noise of PSD q, or given by sigma.
name: second_order_gauss_markov
description: Classical second-order Gauss-Markov process (zeta = 1/sqrt 2), sigma 0.5 m
blocks:
  - name: sway
    type: second_order_gauss_markov
    omega_n_hz: 0.1            # natural frequency 0.1 Hz = 0.628 rad/s
    zeta: 0.7071067811865476
    sigma: 0.5
    units: m
