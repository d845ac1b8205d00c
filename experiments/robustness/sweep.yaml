# Robustness study (issue 30): SVIO and FMC-SVIL (the paper's pipeline) on the
# four Table 5 flights x seeds 1-10, streamed from the simulator, window solves
# bounded by 1 s so a seed gives the same run at any load. Resumable:
#   fmc-svil sweep experiments/robustness/sweep.yaml --out results/robustness --jobs 2
#   /usr/bin/python3 experiments/robustness/table.py results/robustness
# Cost: 40 full flights, ~15-20 min each on 2 cores (rendering included).
pipeline: ../../configs/pipelines/fmc_svil.yaml
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: zigzag_sunny, data: ../../configs/sim/zigzag_sunny.yaml}
  - {name: zigzag_cloudy, data: ../../configs/sim/zigzag_cloudy.yaml}
  - {name: s_shape_sunny, data: ../../configs/sim/s_shape_sunny.yaml}
  - {name: s_shape_cloudy, data: ../../configs/sim/s_shape_cloudy.yaml}
grid:
  seed: 1..10
