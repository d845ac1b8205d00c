# Fault class 'time_jitter' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: time_jitter, start_s: 20, duration_s: 80, sigma_s: 0.002}
