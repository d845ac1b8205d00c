# Fault study (issue 35): every fault class of faults/ (fmc-svil run --faults,
# sim/fault_injection.hpp) on the demo flight and the Zigzag sunny flight
# (seed 1), beside the clean run, the paper's pipeline, window solves bounded
# by 1 s so a run is the same at any load. Resumable:
#   fmc-svil sweep experiments/faults/sweep.yaml --out results/faults --jobs 2
#   /usr/bin/python3 experiments/faults/table.py results/faults
# The flights stream from the simulator; a pre-rendered folder of the same
# flight (fmc-svil simulate) gives the same runs (the frames are the same
# pixels) at a fifth of the cost: copy this file and point data: at it.
pipeline: ../../configs/pipelines/fmc_svil.yaml
set: {svio.window.max_solver_time_s: 1}
flights:
  - {name: demo, data: ../../configs/sim/demo.yaml}
  - {name: zigzag_sunny, data: ../../configs/sim/zigzag_sunny.yaml}
variants:
  - {name: clean}
  - {name: frame_drops, faults: faults/frame_drops.yaml}
  - {name: frame_bursts, faults: faults/frame_bursts.yaml}
  - {name: duplicate_frames, faults: faults/duplicate_frames.yaml}
  - {name: out_of_order_frames, faults: faults/out_of_order_frames.yaml}
  - {name: blackout, faults: faults/blackout.yaml}
  - {name: exposure, faults: faults/exposure.yaml}
  - {name: motion_blur, faults: faults/motion_blur.yaml}
  - {name: imu_gap, faults: faults/imu_gap.yaml}
  - {name: imu_spikes, faults: faults/imu_spikes.yaml}
  - {name: imu_saturation, faults: faults/imu_saturation.yaml}
  - {name: time_offset, faults: faults/time_offset.yaml}
  - {name: time_jitter, faults: faults/time_jitter.yaml}
  - {name: bundle_occlusion, faults: faults/bundle_occlusion.yaml}
  - {name: unmapped_tag, faults: faults/unmapped_tag.yaml}
  - {name: wrong_tag_id, faults: faults/wrong_tag_id.yaml}
  - {name: moved_bundle, faults: faults/moved_bundle.yaml}
  - {name: installation_error, faults: faults/installation_error.yaml}
