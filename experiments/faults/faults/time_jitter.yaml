# Fault class 'time_jitter' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: time_jitter, start_s: 20, duration_s: 80, sigma_s: 0.002}
