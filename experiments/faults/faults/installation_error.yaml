# Fault class 'installation_error' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: installation_error, sigma_m: 0.02, sigma_rad: 0.01}
