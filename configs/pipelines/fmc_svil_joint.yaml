# Beyond the paper: the joint stereo-bundle estimator (Case 4: every corner in
# both cameras, one robust solve, with a covariance) and fusion weights from
# the measurements' covariances (SVIO relative covariance, ATM covariance).
extends: defaults.yaml
atm: {estimator: joint}
fusion:
  factors:
    - {type: relative_pose, source: svio, weight: {policy: covariance, scale: 1.0}}
    - {type: absolute_pose, source: atm, weight: {policy: covariance, scale: 1.0}, loss: {type: huber, scale: 3.0}}
