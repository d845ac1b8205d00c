# The demo flight (scripts/demo): the paper's Zigzag (Sec. 4.2) cut to 24 m along the
# bridge (four lateral passes, past pier 1 and its tag bundle), then home beside the
# bridge at the same 4 m (the paper's flights climb to 10 m for the way home, where our
# SVIO still fails: see experiments/table5): about two minutes of flight. Run:
# scripts/demo, or fmc-svil run configs/pipelines/fmc_svil_joint.yaml --data THIS --out DIR
# (the demo's pipeline; fmc_svil.yaml, the paper's, gives other figures: README.md)
world:
  spans: 5                 # 25 m spans, about 125 m
  span_m: 25.0
  pier_height_m: 7.5
  deck_width_m: 8.5
  girders: 4
  river_start_m: 50.0      # across the third span
  trees: 24
  tag_height_m: 4.0        # bundles on the piers' sides
  takeoff: [3.0, 0.0, 0.2]    # under the first span; body 0.2 m above ground when landed
  installation_sigma_m: 0.0
flight:
  pattern: zigzag
  longitudinal_m: 24
  lateral_m: 8
  leg_m: 8
  height_m: 4
  height_amplitude_m: 0.0
  cruise_speed_mps: 1.0
  still_start_s: 3.0       # at rest for the stationary initialisation
  return_height_m: 4.0     # home at the survey height, beside the piers
camera:
  camchain: ../sensors/d455_camchain.yaml
  rate_hz: 30
imu:
  calibration: ../sensors/d455_imu.yaml
  initial_gyro_bias: [0.002, -0.001, 0.0015]
  initial_accel_bias: [0.02, -0.03, 0.01]
  noise: true
render:
  lighting: sunny
seed: 1
