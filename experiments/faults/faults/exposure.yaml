# Fault class 'exposure' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: exposure, start_s: 40, duration_s: 5, gain: 1.6}
  - {type: exposure, start_s: 80, duration_s: 5, gain: 0.6}
