# The paper's second simulated flight (Sec. 4.2, Table 4): a 3D S-shape under
# the girder bridge, half-sine sweeps 8 m across and 8 m along, 64 m along the
# bridge at 2-6 m height, then up to 10 m and back to the take-off point. Tag
# bundles and odometry drift as in fusion_demo.yaml.
flight:
  pattern: s_shaped
  longitudinal_m: 64
  lateral_m: 8
  leg_m: 8
  height_m: 4
  height_amplitude_m: 2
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
