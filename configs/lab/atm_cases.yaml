# The laboratory experiment of Sec. 4.1 (Table 2, Fig. 7): the D455 at 1-5 m
# and 0-60 degrees from the single 160 mm tag id 0 (Case 1) and the 360 mm 2x2
# bundle of ids 0-3 (Cases 2-4), each station held for 10 s at 30 fps.
# Run: fmc-svil lab configs/lab/atm_cases.yaml --out DIR
camera:
  camchain: ../sensors/d455_camchain.yaml
  rate_hz: 30
distances_m: [1, 2, 3, 4, 5]
angles_deg: [0, 10, 20, 30, 40, 50, 60]
hold_s: 10
cases: [single_tag, bundle_mono, bundle_stereo, joint]
scene:
  tag_size_m: 0.16
  tag_gap_m: 0.04
  tag_height_m: 1.2
render:
  lighting: cloudy        # indoors: uniform light
  tag_samples: 12         # tag edges to 1/24 px (4: 1/8 px, a bias at 5 m)
atm:
  # Edges fitted again (bilinear reads); small tags whose edges do not fit so
  # (under a pixel per cell across an edge) are detected again 2x upsampled.
  detector: {decimate: 1.0, refine_edges: true, subpixel_edges: true, upsample: 2}
  union_choice: reprojection  # Cases 2-3: tag solutions chosen by the bundle's reprojection
  stereo_gate_m: 0.1      # delta of Sec. 3.3
seed: 1
threads: 2
