# Ablation: features per image (the paper: 150 to 200).
#   fmc-svil sweep experiments/ablation/features.yaml --out results/ablation/features --jobs 2
#   scripts/plot_sweep.py results/ablation/features
pipeline: ../../configs/pipelines/fmc_svil.yaml
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
grid:
  seed: 1..10
variants:
  - name: f100
    set: {svio.frontend.max_features: 100, svio.frontend.min_features: 75}
  - name: f200
    set: {svio.frontend.max_features: 200, svio.frontend.min_features: 150}
  - name: f300
    set: {svio.frontend.max_features: 300, svio.frontend.min_features: 225}
