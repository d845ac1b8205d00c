# Fault class 'bundle_occlusion' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: bundle_occlusion, start_s: 0, duration_s: 10000, bundle: pier_1}
