# Weights study, stage 2 (grid): the ATM weight of the paper's fixed scheme
# (SVIO 0.1) from 0.5 to 0.99, on the logged streams of stage 1 (seconds
# per run). Reads results/weights/stage1 (relative to the repository).
#   fmc-svil sweep experiments/weights/stage2_fixed_grid.yaml --out results/weights/stage2_fixed_grid --jobs 2
#   scripts/plot_sweep.py results/weights/stage2_fixed_grid
# After stage1_quick: add --seeds 1..3.
pipeline: ../../configs/pipelines/fmc_fusion.yaml
flights:
  - name: zigzag
    odom: ../../results/weights/stage1/runs/zigzag_seed={seed}/svio.tum
    odom_cov: ../../results/weights/stage1/runs/zigzag_seed={seed}/svio.cov
    fixes: ../../results/weights/stage1/runs/zigzag_seed={seed}/atm.tum
    fixes_cov: ../../results/weights/stage1/runs/zigzag_seed={seed}/atm.cov
    gt: ../../results/weights/stage1/runs/zigzag_seed={seed}/groundtruth.tum
  - name: s_shape
    odom: ../../results/weights/stage1/runs/s_shape_seed={seed}/svio.tum
    odom_cov: ../../results/weights/stage1/runs/s_shape_seed={seed}/svio.cov
    fixes: ../../results/weights/stage1/runs/s_shape_seed={seed}/atm.tum
    fixes_cov: ../../results/weights/stage1/runs/s_shape_seed={seed}/atm.cov
    gt: ../../results/weights/stage1/runs/s_shape_seed={seed}/groundtruth.tum
grid:
  fusion.factors[absolute_pose].weight.value: [0.5, 0.7, 0.9, 0.99]
  seed: 1..10
