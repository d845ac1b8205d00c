# Ablation: sliding-window length in keyframes (the paper: 10).
#   fmc-svil sweep experiments/ablation/window.yaml --out results/ablation/window --jobs 2
#   scripts/plot_sweep.py results/ablation/window
pipeline: ../../configs/pipelines/fmc_svil.yaml
# Window solves bounded by 1 s, not the online 50 ms: a run then gives the
# same result at any machine load (configs/pipelines/fmc_svil_joint_reproducible.yaml).
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
grid:
  svio.window.keyframes: [5, 10, 15]
  seed: 1..10
