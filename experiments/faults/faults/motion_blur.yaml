# Fault class 'motion_blur' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: motion_blur, start_s: 40, duration_s: 5, length_px: 7}
