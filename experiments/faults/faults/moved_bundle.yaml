# Fault class 'moved_bundle' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: moved_bundle, bundle: pier_1, offset_m: [0.3, 0, 0]}
