# First-order Gauss-Markov (exponentially correlated) process (Table 4.2):
# x' = -x/tau + w, Qc = 2 sigma^2 / tau; psi = sigma^2 exp(-|t|/tau).
name: gauss_markov
description: An accelerometer bias instability of 50 ug with a 300 s correlation time
dt: 1.0
blocks:
  - name: bias
    type: gauss_markov
    sigma_ug: 50.0
    tau_s: 300.0
    units: m/s^2
