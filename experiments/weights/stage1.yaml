# Weights study, stage 1: the measurement streams. FMC-SVIL with the joint
# tag estimator (Case 4: fixes with a covariance) on both paper flights, ten
# seeds each (simulator noise and pipeline seed), its window solves bounded by
# 1 s (fmc_svil_joint_reproducible.yaml), so a seed gives the same streams at
# any load (to numerical noise).
# Stage 2 (stage2*.yaml) re-fuses these streams through the fusion module under
# each weight policy, so every policy sees the very same odometry and fixes.
#   fmc-svil sweep experiments/weights/stage1.yaml --out results/weights/stage1 --jobs 2
# Cost: 20 full flights (about 15 min each here, rendering included).
pipeline: ../../configs/pipelines/fmc_svil_joint_reproducible.yaml
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
  - {name: s_shape, data: ../../configs/sim/s_shape_sunny.yaml}
grid:
  seed: 1..10
