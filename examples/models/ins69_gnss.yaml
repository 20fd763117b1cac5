# The 69-state INS error model of ins69.yaml aided by 1 Hz GNSS position fixes (sigma 3 m
# horizontal, 5 m vertical) with one 60 s outage: no fix at t = 1800 ... 1859 s (the last fix
# before it at 1799 s, the next at 1860 s). `covprop analyze` applies the fixes by the Joseph
# update and records the predicted and the updated sigmas at each fix; `--no-updates` gives
# the unaided drift of ins69.yaml.
name: ins69_gnss
description: 69-state INS error model, tactical-grade IMU, 1 Hz GNSS position fixes, one 60 s outage
dt: 1.0
duration: 3600
blocks:
  - name: nav
    type: ins
    latitude_deg: 45.0
    height: 0.0
    velocity_ned: [0.0, 0.0, 0.0]
    attitude_deg: [0.0, 0.0, 0.0]          # roll, pitch, yaw
    initial_sigma_position: [1.0, 1.0, 2.0]      # m
    initial_sigma_velocity: [0.01, 0.01, 0.02]   # m/s
    initial_sigma_attitude_deg: [0.01, 0.01, 0.1]
    accelerometer: accel
    gyroscope: gyro
  - name: accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: gyro
    type: gyroscope
    drift:                {process: random_constant, sigma0_deg_per_h: 1.0}
    scale_factor:         {process: random_constant, sigma0_ppm: 100.0}
    misalignment:         {process: random_constant, sigma0_urad: 100.0}
    mass_unbalance:       {process: random_constant, sigma0_deg_per_h_per_g: 1.0}
    compliance:           {process: random_constant, sigma0_deg_per_h_per_g2: 0.1}
    torquer_nonlinearity: {process: random_constant, sigma0_ppm: 10.0}
    drift_trend:          {process: random_constant, sigma0_deg_per_h_per_h: 0.1}
    unbalance_trend:      {process: random_constant, sigma0_deg_per_h_per_g_per_h: 0.01}
    white_noise_deg_per_sqrt_h: 0.1             # angle random walk
measurements:
  - name: gnss
    kind: position_fix          # nav.r.N, nav.r.E, nav.r.D
    sigma_horizontal: 3.0       # m
    sigma_vertical: 5.0         # m
    period: 1.0                 # s; the first fix at t = 1 s
    outages: [[1799.5, 1859.5]] # s
