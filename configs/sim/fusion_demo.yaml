# A flight under the paper's simulated bridge (Sec. 4.2): 120 m, piers every
# 25 m with a 2x2 tag bundle 4 m above ground, plus one in front of the
# take-off point. Zigzag as in Table 4 (8 m lateral, 8 m legs, 4 m high),
# extended to the bridge's length. The odometry drifts like a VIO.
flight:
  pattern: zigzag
  longitudinal_m: 120
  lateral_m: 8
  leg_m: 8
  height_m: 4
  speed_mps: 1.0
  rate_hz: 30
  hover_s: 2
  takeoff: {x: -3.0, y: 0.0, z: 0.0, qw: 1.0, qx: 0.0, qy: 0.0, qz: 0.0}
odometry:
  scale_error: 0.02
  yaw_drift_deg_per_m: 0.08
  pitch_drift_deg_per_m: 0.01
  position_noise_m_per_sqrt_m: 0.01
  rotation_noise_deg_per_sqrt_m: 0.05
fixes:
  bundles: [[-1.0, 0.0, 0.5], [22.0, 0.0, 4.0], [47.0, 0.0, 4.0], [72.0, 0.0, 4.0], [97.0, 0.0, 4.0]]
  range_m: 3.0
  rate_hz: 5
  max_per_pass: 10
  sigma_position_m: 0.03
  sigma_rotation_deg: 0.5
seed: 1
