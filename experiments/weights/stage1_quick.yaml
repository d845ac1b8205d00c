# Stage 1 on a laptop budget: the first 60 s of each flight, three seeds.
#   fmc-svil sweep experiments/weights/stage1_quick.yaml --out results/weights/stage1 --jobs 2
# (stage 2 reads that folder; the full stage 1 refuses a folder of quick runs:
# move it away first.)
pipeline: ../../configs/pipelines/fmc_svil_joint_reproducible.yaml
flights:
  - {name: zigzag, data: ../../configs/sim/zigzag_sunny.yaml, duration: 60}
  - {name: s_shape, data: ../../configs/sim/s_shape_sunny.yaml, duration: 60}
grid:
  seed: 1..3
