# The 69-state INS error model: 9 navigation errors (NED position, velocity, psi-angle attitude)
# + 12 accelerometer + 48 gyroscope error states (Examples 4.5 and 4.6), a tactical-grade IMU,
# stationary and level at 45 deg latitude, heading north. The sensor errors drive the navigation
# errors through the sensitivity matrices at this operating point (eq. 4.81 form).
# Schuler, vertical-channel and random-constant modes have no steady state: `covprop steady`
# names those states and exits 3.
name: ins69
description: 69-state INS error model, tactical-grade IMU, stationary at 45 deg latitude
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
