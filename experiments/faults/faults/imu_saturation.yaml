# Fault class 'imu_saturation' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: imu_saturation, start_s: 20, duration_s: 80, accel_mps2: 11, gyro_radps: 0.6}
