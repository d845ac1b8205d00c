# Fault class 'imu_gap' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: imu_gap, start_s: 45, duration_s: 0.5}
