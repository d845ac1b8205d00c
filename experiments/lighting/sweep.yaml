# Lighting: the same flights under the sunny sky (hard deck shadow, glare)
# and the cloudy one (uniform diffuse light), as the paper's field results
# differ by weather (Table 8), on the paper's bridge and the field-bridge preset.
#   fmc-svil sweep experiments/lighting/sweep.yaml --out results/lighting --jobs 2
#   scripts/plot_sweep.py results/lighting
pipeline: ../../configs/pipelines/fmc_svil.yaml
# Window solves bounded by 1 s, not the online 50 ms: a run then gives the
# same result at any machine load (configs/pipelines/fmc_svil_joint_reproducible.yaml).
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml}
  - {name: field, data: ../../configs/sim/field_bridge_sunny.yaml}
grid:
  sim.render.lighting: [sunny, cloudy]
  seed: 1..10
