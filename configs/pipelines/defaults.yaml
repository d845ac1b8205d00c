# Shared defaults of every pipeline: the paper's method (FMC-SVIL, Fig. 2)
# with our SVIO settings. A pipeline says `extends: defaults.yaml` and then
# only what it changes (maps merge key by key; lists and values replace; a
# section set to null is switched off). configs/pipelines/fmc_svil.yaml is the
# paper's method, svio_only.yaml SVIO alone, fmc_svil_joint.yaml our Case 4
# tag estimator with covariance weights.
#
# The fusion module (Sec. 3.4): SVIO relative factors weighted 0.1, ATM
# absolute factors weighted 0.9 (Eq. 23), identity information.
fusion:
  odometry_source: svio
  horizon_s: 120                 # older nodes are held fixed
  solve_every: 1                 # solve after every attached fix
  transform_time_constant_s: 10  # recency weighting of T_world_IR
  # T_world_IR from the nodes that carry a fix (graph/fusion/global_pose_graph.hpp):
  # the fix-less nodes before a pass are bent by its first fix, and averaging
  # them carried the bend down the next leg. Online APE (m) off -> on, `fmc-svil
  # fuse` replays of seed-1 runs (experiments/table5/findings.md): Zigzag sunny
  # 0.378 -> 0.434, cloudy 0.434 -> 0.373, S sunny 0.825 -> 0.690, S cloudy
  # 0.263 -> 0.248, field bridge sunny 0.894 -> 0.521, cloudy 0.329 -> 0.303,
  # the demo (joint pipeline) 0.157 -> 0.147.
  transform_from_fixes: true
  # T_world_IR as yaw and position only (4 dof; graph/fusion/global_pose_graph.hpp):
  # the tags' roll and pitch noise stays out of it. Paper pipeline, seed 1,
  # online APE (m) off -> on: Zigzag sunny 0.565 -> 0.375, cloudy 0.438 -> 0.443,
  # S sunny 0.860 -> 0.828, cloudy 0.238 -> 0.263 (experiments/table5/findings.md).
  gravity_aligned: true
  # Innovation gate on tag fixes (graph/fusion/global_pose_graph.hpp), off (0). At
  # position_m 0.5 it dropped the paper pipeline's flipped Case 3 fixes on
  # logged runs (demo 0.497 -> 0.347 m, sunny Zigzag 75 s 0.811 -> 0.191 m);
  # with odometry drifting 2 % it drops good fixes too, so it is off (0).
  # tilt_deg drops fixes whose roll and pitch disagree with SVIO's (gravity
  # aligned) by more than that: a flip tilts a fix by tens of degrees, good
  # Case 3 fixes stay within ~1 deg (S-shaped sunny: a 4.6 m flip at 35 deg
  # dropped, smoothed APE 0.338 -> 0.266 m; the other three flights unchanged).
  fix_gate: {position_m: 0, tilt_deg: 5, growth_per_m: 0.02, after_fixes: 3, reopen_after: 10}
  max_association_gap_s: 0.1
  # Warm-started solves converge in 2-4 steps; a step under ~1e-6 of the
  # coordinates (0.1 mm at 100 m) ends them. The drift between two fixes is
  # the chain's slowest mode (eigenvalue ~ w (pi/N)^2 for N nodes, 1e-7 at
  # 120 s): Ceres' first trust region (1e4, damping 1e-4 diag) held it back
  # for 10+ steps; 1e8 starts near Gauss-Newton (fusion benchmark: 4.8 -> 2.7
  # iterations per solve, 9 -> 0 of 40 unconverged; 1e12 overshoots more often
  # where a minute of yaw drift makes the correction nonlinear).
  solver: {max_iterations: 10, function_tolerance: 1.0e-6, parameter_tolerance: 1.0e-6,
           initial_trust_region_radius: 1.0e8, linear_solver: sparse_normal_cholesky,
           num_threads: 1}
  factors:
    - {type: relative_pose, source: svio, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}, loss: {type: huber, scale: 1.0}}
# The ATM (Sec. 3.3) and the SVIO frontend (Sec. 3.2.1), read by the end-to-end
# run; `fmc-svil check-config` validates them.
atm:
  estimator: bundle_stereo    # the paper's Case 3; joint is our Case 4
  stereo_gate_m: 0.1          # delta of Sec. 3.3
  # A bundle whose tags the stereo pair measures (corners triangulated, at
  # least 4 px of disparity) at more than 1.5x or under 1/1.5 of their mapped
  # size gives no fix (scale_mismatch, counted in metrics.json): a size in the
  # wrong unit moves every fix along its rays and passes the gate above.
  stereo_scale_gate: 1.5
  stereo_scale_min_disparity_px: 4.0
  # Which IPPE solution of each tag enters Eq. 18: union_cost (least Eq. 18
  # cost) or reprojection (the union that reprojects the bundle's corners best;
  # the lab uses it: the far bundle's tags flip alike, fooling Eq. 18).
  union_choice: union_cost
  # min_white_black_diff 30 detects 2.5x faster but loses tags in sunny shadow
  # (frontends/tag_detector.hpp); libapriltag's 5 is kept. subpixel_edges fits
  # every tag's edges again with bilinear reads (frontends/tag_edge_refiner.hpp;
  # corners at 5 m 0.22 -> 0.07-0.11 px RMS, no outward bias; the paper's
  # pipeline on the demo flight 0.494 -> 0.139 m). upsample: 2 detects tags
  # under 40 px again in a 2x upsampled crop (0.22 -> 0.13 px; off).
  detector: {decimate: 2.0, refine_edges: true, min_white_black_diff: 5, upsample: 1,
             subpixel_edges: true}
  # Where tags are looked for (graph/tags/tag_search.hpp): in the regions the tag
  # map and the last world pose, carried to the frame by the IMU, predict
  # (grown by the pose's uncertainty; the rest of the image flat, so the fixes
  # are the whole frame's), in full every full_frame_every frames and where
  # the prediction is unsure; predicted: false searches every frame in full
  # (experiments/pipeline_benchmark).
  search: {predicted: true, full_frame_every: 30, drift_per_m: 0.02, margin_px: 16}
# Corners come from pyramid level 1 above each cell's noise floor
# (detection_level: 1, noise_factor: 10; see frontends/stereo_klt_tracker.hpp).
# stereo_matching: every_frame re-matches left to right on each frame; the
# paper's bootstrap (right tracked on its own after the first match) lets the
# two streams drift apart and biases depth (Zigzag 40 s: 0.18 m vs 0.14 m APE).
# keyframe.parallax: mean (the paper), median, which ends the two return-leg
# failures of the weights study but costs the Zigzags, or trimmed_mean
# (parallax_trim of the values dropped at each end; frontends/stereo_klt_tracker.hpp).
# independent_back_check (checks every_frame's seeded stereo matches afresh),
# stereo_min_baseline_information (no stereo match along near-horizontal edges)
# and stereo_epipolar_snap (each match moved onto its epipolar curve) are off:
# measured on one seed only so far (experiments/table5/findings.md).
svio:
  frontend: {max_features: 200, min_features: 150, grid: [4, 6], min_distance_px: 20,
             stereo_matching: every_frame,
             keyframe: {parallax_px: 10, min_track_ratio: 0.5, parallax: mean}}
  # The start (frontends/stationary_initializer.hpp, graph/svio/visual_inertial_initializer.hpp):
  # auto is stationary at rest, dynamic once the drone is seen moving.
  initialization: {mode: auto, window_s: 1.0}
  # The window's health each frame (graph/svio/svio_health.hpp): ok, degraded or
  # diverged, in frames.csv, one log line per change, time in each state in
  # metrics.json. Diverged (most observations reject the state, the velocity
  # leaves the IMU's prediction, a bias jumps) restarts the window from the
  # last ok keyframe propagated by the IMU (or, when the IMU is what vision
  # contradicts, from the landmarks' pose).
  # IMU samples more than max_imu_gap_s apart are a gap: the frames inside are
  # dropped and the next one restarts the window from vision ("IMU gap").
  health: {near_depth_m: 15.0, min_near_landmarks: 8, min_tracked_landmarks: 15,
           max_outlier_fraction: 0.5, degraded_outlier_fraction: 0.25, max_imu_gap_s: 0.1}
  # The window's IMU noise: the Kalibr calibration's densities and random
  # walks times these (graph/svio/svio_odometry.hpp has what 0.1x gyro walk did).
  imu_noise_scale: {gyro_noise: 1.0, accel_noise: 1.0, gyro_random_walk: 1.0, accel_random_walk: 1.0}
  window:
    keyframes: 10
    # The frontend's accuracy (KLT: ~0.06 px median, 90th percentile 0.3 px,
    # a tail to ~1 px at occluding contours) sets the reprojection noise, and the outlier gate at
    # 3 sigma drops contour tracks, which slide along crowns and edges and
    # otherwise bias scale and the accelerometer bias. Landmarks beyond 35 m
    # (stereo disparity under 1.2 px) get no stereo depth: at tree crowns and
    # the horizon the disparity is off by ~0.2 px, a fifth of it (they are far
    # points, below). SVIO APE RMSE,
    # Zigzag sunny (first 225 s) / S-shaped sunny: 0.81 / - m with 1 px, 3 px,
    # 60 m; 0.64 / 0.98 m with 35 m; 0.31 / 0.61 m with all three as here.
    pixel_sigma: 0.5
    outlier_px: 1.5
    max_depth_m: 35.0
    # A new landmark (stereo or two-view depth) whose other views in the window
    # disagree with it waits: in a turn in place a rotation error alone makes a
    # two-view angle, and such depths dragged the window off (SVIO APE RMSE,
    # Zigzag cloudy 0.825 -> 0.316 m, S-shaped sunny 2.391 -> 1.430 m).
    validate_new_landmarks: true
    # The far field: a corner whose right ray is parallel to its left one
    # within 1.2 px (beyond max_depth_m) is kept as a far point (starts at
    # 35 m; the motion then sets its depth) for the rotation it holds, and a corner
    # without a stereo match gets no two-view depth: in the turn at 10 m, where
    # nearly all corners are far, two-view angles are rotation error and track
    # noise (points at 50-150 m started at 0.3-6 m) and turned the yaw as the
    # drone moved off. SVIO APE RMSE (m), max_solver_time_s 1, 2026-12-21, with
    # (before: far points dropped, two-view depths): seed 1 Zigzag sunny 0.682
    # (0.844), cloudy 0.385 (0.316), S-shaped sunny 0.946 (1.430), cloudy 0.240
    # (0.305); Zigzag sunny seeds 2 and 4 1.370 (1.911), 0.672 (7.464);
    # S-shaped sunny seeds 2 and 3 0.745 (0.684), 1.065 (1.017); the demo
    # flight 0.260 (0.165). Five better, four worse by at most 0.1 m; sum 6.37
    # against 14.14 m. Either alone fails somewhere (experiments/table5/findings.md).
    far_point_disparity_px: 1.2
    two_view_landmarks: false
    max_iterations: 8
    max_solver_time_s: 0.05
    factors:
      - {type: imu_preintegration}
      - {type: stereo_reprojection, camera: left, loss: {type: huber, scale: 1.0}}
      - {type: stereo_reprojection, camera: right, loss: {type: huber, scale: 1.0}}
      - {type: stereo_depth, loss: {type: huber, scale: 1.0}}
      - {type: marginalization_prior}
plugins: []
seed: 1
