# Ablation: sliding-window length in keyframes (the paper: 10).
#   fmc-svil sweep experiments/ablation/window.yaml --out results/ablation/window --jobs 2
#   scripts/plot_sweep.py results/ablation/window
pipeline: ../../configs/pipelines/fmc_svil.yaml
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
grid:
  svio.window.keyframes: [5, 10, 15]
  seed: 1..10
