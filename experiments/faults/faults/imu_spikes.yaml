# Fault class 'imu_spikes' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: imu_spikes, start_s: 20, duration_s: 80, probability: 0.005, accel_mps2: 30, gyro_radps: 2}
