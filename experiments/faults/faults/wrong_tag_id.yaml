# Fault class 'wrong_tag_id' of experiments/faults (sweep.yaml): fmc-svil run --faults THIS
# Without a seed: of its own the draws take the run's seed (the sweep's seed axis).
faults:
  - {type: wrong_tag_id, tag: 5, as: 1}
