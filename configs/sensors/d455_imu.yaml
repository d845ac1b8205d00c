# D455 IMU (BMI055), Kalibr imu.yaml, continuous-time noise (paper Table 3).
imu0:
  rostopic: /camera/imu
  update_rate: 200.0
  accelerometer_noise_density: 1.37516511e-2   # m/s^2/sqrt(Hz)
  accelerometer_random_walk: 4.10302365e-4     # m/s^3/sqrt(Hz)
  gyroscope_noise_density: 1.82007349e-3       # rad/s/sqrt(Hz)
  gyroscope_random_walk: 1.43678513e-5         # rad/s^2/sqrt(Hz)
  time_offset: 0.0
