# Undamped sinusoid of random amplitude and phase (Table 4.1): psi = sigma^2 cos(w0 tau).
name: sinusoid
description: A 1 Hz vibration of 0.01 m/s^2 rms
blocks:
  - name: vibration
    type: sinusoid
    sigma: 0.01
    omega0_hz: 1.0
    units: m/s^2
