# White noise of two-sided PSD q (Table 4.1): no state, one output with R = q.
name: white_noise
description: Gyro angle random walk as a white rate noise, 0.1 deg/sqrt(h)
blocks:
  - name: rate_noise
    type: white_noise
    q_deg_per_sqrt_h: 0.1      # random-walk coefficient; q = (0.1 pi/180/60)^2 rad^2/s
    units: rad/s
