# Fault class 'duplicate_frames' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: duplicate_frames, start_s: 20, duration_s: 80, probability: 0.05}
