# The paper's fusion module (Sec. 3.4): SVIO relative factors weighted 0.1,
# ATM absolute factors weighted 0.9 (Eq. 23), identity information.
# Used by `fmc-svil fuse` and the fusion benchmark.
fusion:
  odometry_source: svio
  horizon_s: 120                 # older nodes are held fixed
  solve_every: 1                 # solve after every attached fix
  transform_time_constant_s: 10  # recency weighting of T_world_IR
  max_association_gap_s: 0.1
  # Warm-started solves converge in 2-3 steps; a step under ~1e-6 of the
  # coordinates (0.1 mm at 100 m) ends them.
  solver: {max_iterations: 10, function_tolerance: 1.0e-6, parameter_tolerance: 1.0e-6,
           linear_solver: sparse_normal_cholesky, num_threads: 1}
  factors:
    - {type: relative_pose, source: svio, weight: {policy: fixed, value: 0.1}}
    - {type: absolute_pose, source: atm, weight: {policy: fixed, value: 0.9}, loss: {type: huber, scale: 1.0}}
plugins: []
seed: 1
