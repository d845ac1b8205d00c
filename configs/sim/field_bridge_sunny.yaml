# The field bridge (Sec. 5.1): a flight along three spans and back under the
# bridge, sunny lighting. Run: fmc-svil simulate configs/sim/field_bridge_sunny.yaml --out DIR
world:
  spans: 8                 # the field bridge: 8 spans, about 200 m
  span_m: 25.0
  pier_height_m: 7.5
  deck_width_m: 8.5
  girders: 4
  river_start_m: 50.0      # across the third span
  trees: 24
  tag_height_m: 4.0        # bundles on the piers' sides
  takeoff: [3.0, 0.0, 0.2]    # under the first span; body 0.2 m above ground when landed
  tagged_piers: [1, 2, 3]  # tags on three piers, as on the field bridge
  installation_sigma_m: 0.0
flight:
  pattern: traverse       # take off, weave along three spans under the deck and back
  longitudinal_m: 75
  lateral_m: 8
  leg_m: 8
  height_m: 4
  height_amplitude_m: 0.0
  cruise_speed_mps: 0.55   # Table 7: 0.46-0.65 m/s on average
  still_start_s: 3.0       # at rest for the stationary initialisation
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
