# Fault class 'imu_gap' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: imu_gap, start_s: 45, duration_s: 0.5}
