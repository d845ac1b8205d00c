# Fault class 'blackout' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: blackout, start_s: 50, duration_s: 2}
