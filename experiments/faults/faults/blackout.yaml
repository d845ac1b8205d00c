# Fault class 'blackout' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: blackout, start_s: 50, duration_s: 2}
