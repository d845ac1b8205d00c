# Fault class 'duplicate_frames' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: duplicate_frames, start_s: 20, duration_s: 80, probability: 0.05}
