# Fault class 'frame_drops' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: frame_drops, start_s: 20, duration_s: 80, probability: 0.1}
