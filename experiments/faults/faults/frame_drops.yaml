# Fault class 'frame_drops' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: frame_drops, start_s: 20, duration_s: 80, probability: 0.1}
