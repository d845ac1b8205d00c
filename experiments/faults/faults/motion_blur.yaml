# Fault class 'motion_blur' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: motion_blur, start_s: 40, duration_s: 5, length_px: 7}
