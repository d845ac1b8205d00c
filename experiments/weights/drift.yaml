# Weights study on drift-model streams (no rendering; covariance sidecars
# beside them): the paper's fixed weights against the adaptive policies, 10
# seeds of each path, seconds per run.
#   experiments/weights/make_drift_flights.sh
#   fmc-svil sweep experiments/weights/drift.yaml --out results/weights/drift_policies --jobs 2
#   scripts/plot_sweep.py results/weights/drift_policies
pipeline: ../../configs/pipelines/fmc_fusion.yaml
flights:
  - name: zigzag
    odom: ../../results/weights/drift/zigzag_seed={seed}/odom.tum
    fixes: ../../results/weights/drift/zigzag_seed={seed}/atm.tum
    gt: ../../results/weights/drift/zigzag_seed={seed}/gt.tum
  - name: s_shape
    odom: ../../results/weights/drift/s_shape_seed={seed}/odom.tum
    fixes: ../../results/weights/drift/s_shape_seed={seed}/atm.tum
    gt: ../../results/weights/drift/s_shape_seed={seed}/gt.tum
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
