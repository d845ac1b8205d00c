# Fault class 'bundle_occlusion' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: bundle_occlusion, start_s: 0, duration_s: 10000, bundle: pier_1}
