# Ablation: tag installation error (the mapped bundle poses off the true
# ones by this sigma, per axis) from 0 to 5 cm.
#   fmc-svil sweep experiments/ablation/installation.yaml --out results/ablation/installation --jobs 2
#   scripts/plot_sweep.py results/ablation/installation
pipeline: ../../configs/pipelines/fmc_svil.yaml
# Window solves bounded by 1 s, not the online 50 ms: a run then gives the
# same result at any machine load (configs/pipelines/fmc_svil_joint_reproducible.yaml).
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
grid:
  sim.world.installation_sigma_m: [0.0, 0.01, 0.02, 0.05]
  seed: 1..10
