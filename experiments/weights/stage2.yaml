# Weights study, stage 2: the paper's fixed weights (0.1 / 0.9, Eq. 23)
# against the adaptive policies, on the logged streams of stage 1 (seconds
# per run). Reads results/weights/stage1 (relative to the repository).
#   fmc-svil sweep experiments/weights/stage2.yaml --out results/weights/stage2 --jobs 2
#   scripts/plot_sweep.py results/weights/stage2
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
  seed: 1..10
variants:
  - name: paper                      # fixed 0.1 / 0.9, identity information
  - name: covariance                 # information from each measurement's covariance
    set:
      fusion.factors[relative_pose].weight: {policy: covariance}
      fusion.factors[absolute_pose].weight: {policy: covariance}
  - name: residual                   # variance components from the residuals, identity information
    set:
      fusion.factors[relative_pose].weight: {policy: residual, initial: 0.1}
      fusion.factors[absolute_pose].weight: {policy: residual, initial: 0.9}
  - name: residual-covariance        # covariances rescaled by their variance components
    set:
      fusion.factors[relative_pose].weight: {policy: residual, covariance: true}
      fusion.factors[absolute_pose].weight: {policy: residual, covariance: true}
