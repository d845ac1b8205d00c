# Ablation: which ATM estimator gives the fixes (Sec. 4.1's Cases 1-4:
# one tag, the bundle in the left camera, the bundle in both cameras with the
# stereo gate and SLERP (the paper), our joint stereo-bundle estimator).
#   fmc-svil sweep experiments/ablation/atm_case.yaml --out results/ablation/atm_case --jobs 2
#   scripts/plot_sweep.py results/ablation/atm_case
pipeline: ../../configs/pipelines/fmc_svil.yaml
# Window solves bounded by 1 s, not the online 50 ms: a run then gives the
# same result at any machine load (configs/pipelines/fmc_svil_joint_reproducible.yaml).
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
grid:
  atm.estimator: [single_tag, bundle_mono, bundle_stereo, joint]
  seed: 1..10
