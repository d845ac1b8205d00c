# Fault class 'imu_spikes' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: imu_spikes, start_s: 20, duration_s: 80, probability: 0.005, accel_mps2: 30, gyro_radps: 2}
