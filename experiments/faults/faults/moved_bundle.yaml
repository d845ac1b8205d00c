# Fault class 'moved_bundle' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: moved_bundle, bundle: pier_1, offset_m: [0.3, 0, 0]}
