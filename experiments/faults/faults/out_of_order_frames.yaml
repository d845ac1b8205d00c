# Fault class 'out_of_order_frames' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: out_of_order_frames, start_s: 20, duration_s: 80, probability: 0.05}
