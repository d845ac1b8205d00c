# Fault class 'unmapped_tag' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: unmapped_tag, tag: 5}
