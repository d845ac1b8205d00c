# Fault class 'frame_bursts' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: frame_drops, start_s: 35, duration_s: 1, probability: 1}
  - {type: frame_drops, start_s: 70, duration_s: 1, probability: 1}
