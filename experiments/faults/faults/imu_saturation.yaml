# Fault class 'imu_saturation' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: imu_saturation, start_s: 20, duration_s: 80, accel_mps2: 11, gyro_radps: 0.6}
