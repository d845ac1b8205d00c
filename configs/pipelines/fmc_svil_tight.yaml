# Tightly coupled FMC-SVIL (issue 32): the paper's pipeline with the ATM's
# accepted corners inside SVIO's sliding window. Each corner of the fix's
# bundle, in each camera, is an anchored_bundle_tag factor on its keyframe's
# pose and on the world anchor of IR (yaw and position, one state of the
# window kept across slides, marginalisation and restarts), so the tags correct
# SVIO's own velocity, biases and attitude while they are in view. The first
# fix places IR in the world; the online output (trajectory.tum) is then the
# window's pose in the world, with nothing written before it (svio.tum stays in
# IR). The global pose graph runs on top for the smoothed trajectory.
# Run: fmc-svil run configs/pipelines/fmc_svil_tight.yaml --data FLIGHT --out DIR
extends: fmc_svil.yaml
svio:
  window:
    # Each keyframe's corners against the window before they enter it
    # (graph/svio/sliding_window_estimator.hpp, TagGateSettings): within the
    # chi-square bound they are taken; beyond it, if the anchor fitted to them
    # moves the keyframe by at most what SVIO may have drifted since the last
    # tags (0.3 m + 2 % of the path, above SVIO's final drift on the Table 5
    # flights in experiments/robustness), the window forgets the anchor its prior held and starts it at
    # the fit; farther, they are dropped (a mis-identified or flipped bundle).
    tag_gate: {enabled: true, quantile: 0.999, drift_fraction: 0.02, min_drift_m: 0.3}
    factors:
      - {type: imu_preintegration}
      - {type: stereo_reprojection, camera: left, loss: {type: huber, scale: 1.0}}
      - {type: stereo_reprojection, camera: right, loss: {type: huber, scale: 1.0}}
      - {type: stereo_depth, loss: {type: huber, scale: 1.0}}
      - {type: marginalization_prior}
      # A corner's pixel noise (rendered corners: 0.2-0.3 px, libapriltag's
      # bias on small tags beyond) and a Huber loss at 2 sigma; only the
      # keyframe's own frame (1 ms).
      - {type: anchored_bundle_tag, source: atm, sigma: 0.5, max_time_difference_s: 0.001,
         loss: {type: huber, scale: 2.0}}
