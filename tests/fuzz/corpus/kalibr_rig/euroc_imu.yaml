1# euroc: the EuRoC MAV VI-Sensor's ADIS16448 IMU at 200 Hz, from EuRoC's imu0/sensor.yaml
# (continuous-time densities).
imu0:
  T_i_b:
    - [1, 0, 0, 0]
    - [0, 1, 0, 0]
    - [0, 0, 1, 0]
    - [0, 0, 0, 1]
  accelerometer_noise_density: 0.002
  accelerometer_random_walk: 0.003
  gyroscope_noise_density: 0.00016968
  gyroscope_random_walk: 1.9393e-05
  model: calibrated
  rostopic: /imu0
  time_offset: 0.0
  update_rate: 200
