# Beyond the paper: the joint stereo-bundle estimator (Case 4: every corner in
# both cameras, one robust solve, then a photometric refinement over every
# pixel of the tags, with a covariance) and fusion weights from the
# measurements' covariances (SVIO relative covariance, ATM covariance).
extends: defaults.yaml
atm:
  estimator: joint
  # The refinement removes libapriltag's corner bias on small (far) tags; off,
  # Case 4 is the corner solve alone (experiments/lab: 3 cm vs 3 mm at 5 m).
  photometric: {enabled: true, max_pixels_per_tag: 250, huber_dn: 8.0}
fusion:
  factors:
    - {type: relative_pose, source: svio, weight: {policy: covariance, scale: 1.0}}
    - {type: absolute_pose, source: atm, weight: {policy: covariance, scale: 1.0}, loss: {type: huber, scale: 3.0}}
