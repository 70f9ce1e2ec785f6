1# xr_headset: a consumer MEMS IMU at 1 kHz (noise of the order of current 6-axis parts'
# datasheets; continuous-time densities, as Kalibr writes them).
imu0:
  T_i_b:
    - [1.0, 0.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0, 0.0]
    - [0.0, 0.0, 0.0, 1.0]
  accelerometer_noise_density: 0.0008
  accelerometer_random_walk: 0.0004
  gyroscope_noise_density: 0.00008
  gyroscope_random_walk: 0.00001
  model: calibrated
  rostopic: /imu0
  time_offset: 0.0
  update_rate: 1000.0
