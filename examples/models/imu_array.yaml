# An IMU array: the navigation error model driven by the mean of ten tactical-grade IMUs
# (609 states: 9 nav + 10 x (12 accel + 48 gyro)). Each IMU's errors enter with weight 1/10,
# so independent sensor errors average down by sqrt(10).
name: imu_array
description: Navigation errors of a ten-IMU array, stationary at 45 deg latitude
dt: 1.0
duration: 3600
blocks:
  - name: nav
    type: ins
    latitude_deg: 45.0
    imus:
      - {accelerometer: imu1.accel, gyroscope: imu1.gyro}
      - {accelerometer: imu2.accel, gyroscope: imu2.gyro}
      - {accelerometer: imu3.accel, gyroscope: imu3.gyro}
      - {accelerometer: imu4.accel, gyroscope: imu4.gyro}
      - {accelerometer: imu5.accel, gyroscope: imu5.gyro}
      - {accelerometer: imu6.accel, gyroscope: imu6.gyro}
      - {accelerometer: imu7.accel, gyroscope: imu7.gyro}
      - {accelerometer: imu8.accel, gyroscope: imu8.gyro}
      - {accelerometer: imu9.accel, gyroscope: imu9.gyro}
      - {accelerometer: imu10.accel, gyroscope: imu10.gyro}
  - name: imu1.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu1.gyro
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
  - name: imu2.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu2.gyro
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
  - name: imu3.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu3.gyro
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
  - name: imu4.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu4.gyro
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
  - name: imu5.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu5.gyro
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
  - name: imu6.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu6.gyro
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
  - name: imu7.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu7.gyro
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
  - name: imu8.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu8.gyro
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
  - name: imu9.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu9.gyro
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
  - name: imu10.accel
    type: accelerometer
    bias:          {process: random_constant, sigma0_mg: 1.0}
    scale_factor:  {process: random_constant, sigma0_ppm: 300.0}
    misalignment:  {process: random_constant, sigma0_urad: 100.0}
    nonlinearity:  {process: random_constant, sigma0_ug_per_g2: 10.0}
    white_noise_m_per_s_per_sqrt_h: 0.05        # velocity random walk
  - name: imu10.gyro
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
