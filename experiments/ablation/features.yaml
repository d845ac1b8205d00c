# Ablation: features per image (the paper: 150 to 200).
#   fmc-svil sweep experiments/ablation/features.yaml --out results/ablation/features --jobs 2
#   scripts/plot_sweep.py results/ablation/features
pipeline: ../../configs/pipelines/fmc_svil.yaml
# Window solves bounded by 1 s, not the online 50 ms: a run then gives the
# same result at any machine load (configs/pipelines/fmc_svil_joint_reproducible.yaml).
set: {svio.window.max_solver_time_s: 1}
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
