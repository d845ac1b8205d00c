# Fault class 'time_offset' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: time_offset, start_s: 30, duration_s: 60, offset_s: 0.01}
