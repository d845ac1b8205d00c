# The paper's simulated flight (Sec. 4.2, Table 4): a planar zigzag 4 m above
# the ground under a girder bridge with 25 m spans -- lateral passes of 8 m
# joined by 8 m steps, 64 m along the bridge (136 m), then up to 10 m and back
# to the take-off point. A 2x2 tag bundle hangs on the side of each pier 4 m
# above the ground, and one stands in front of the take-off point. The
# odometry drifts like a VIO (scale error, yaw drift, random walk).
flight:
  pattern: zigzag
  longitudinal_m: 64
  lateral_m: 8
  leg_m: 8
  height_m: 4
  speed_mps: 1.0
  rate_hz: 30
  hover_s: 2
  return_home: true
  takeoff: {x: -3.0, y: 0.0, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
odometry:
  scale_error: 0.02
  yaw_drift_deg_per_m: 0.05
  pitch_drift_deg_per_m: 0.01
  position_noise_m_per_sqrt_m: 0.01
  rotation_noise_deg_per_sqrt_m: 0.05
fixes:
  # World positions of the bundles: take-off, piers at x = 25 m and 50 m.
  bundles: [[-1.0, 0.0, 0.5], [25.0, -4.6, 4.0], [50.0, -4.6, 4.0]]
  range_m: 5.0
  rate_hz: 5
  max_per_pass: 15
  sigma_position_m: 0.03
  sigma_rotation_deg: 0.5
seed: 1
