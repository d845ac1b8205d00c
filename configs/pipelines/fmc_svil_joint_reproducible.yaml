# fmc_svil_joint.yaml for studies that must give the same numbers on any
# machine (experiments/weights/stage1.yaml): the window solves are bounded by
# 1 s instead of the online 50 ms. Under the 50 ms bound a run's result
# depends on the machine's load (a solve cut short ends elsewhere): the same
# Zigzag seed gave 1.18 m and 1.90 m at two loads. At 1 s the solves run their
# iterations out: three runs of a seed's first 40 s at two loads agreed to
# 1e-9 m (the files' last digit).
extends: fmc_svil_joint.yaml
svio:
  window:
    max_solver_time_s: 1.0
