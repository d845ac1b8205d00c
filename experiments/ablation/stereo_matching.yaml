# Ablation: stereo matching as the paper does it (left-right KLT only to
# bootstrap new features, the right stream tracked on its own) against
# re-matching left to right on every frame (VINS-Fusion style).
#   fmc-svil sweep experiments/ablation/stereo_matching.yaml --out results/ablation/stereo_matching --jobs 2
#   scripts/plot_sweep.py results/ablation/stereo_matching
pipeline: ../../configs/pipelines/fmc_svil.yaml
# Window solves bounded by 1 s, not the online 50 ms: a run then gives the
# same result at any machine load (configs/pipelines/fmc_svil_joint_reproducible.yaml).
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
grid:
  svio.frontend.stereo_matching: [bootstrap, every_frame]
  seed: 1..10
