# Fault class 'installation_error' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: installation_error, sigma_m: 0.02, sigma_rad: 0.01}
