# Fault class 'wrong_tag_id' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
seed: 1
faults:
  - {type: wrong_tag_id, tag: 5, as: 1}
