# Fusion with information from the measurements' covariances (sidecars
# odom.tum.cov, atm.tum.cov) instead of the paper's fixed weights.
fusion:
  horizon_s: 120
  solver: {max_iterations: 10}
  factors:
    - {type: relative_pose, source: svio, weight: {policy: covariance, scale: 1.0}}
    - {type: absolute_pose, source: atm, weight: {policy: covariance, scale: 1.0}, loss: {type: huber, scale: 3.0}}
