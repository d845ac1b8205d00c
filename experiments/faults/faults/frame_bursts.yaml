# Fault class 'frame_bursts' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: frame_drops, start_s: 35, duration_s: 1, probability: 1}
  - {type: frame_drops, start_s: 70, duration_s: 1, probability: 1}
