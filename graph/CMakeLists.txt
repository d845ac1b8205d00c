# The factor graphs (one library, by role): solver/ the engine that assembles
# registered factors into Ceres problems and marginalises; svio/ the sliding
# window, its start and its health (Sec. 3.2); tags/ the ATM's bundle
# estimators and where tags are searched (Sec. 3.3); fusion/ the global pose
# graph (Sec. 3.4); fmc_svil_pipeline the three together.
fmc_add_library(fmc_graph
  SOURCES solver/factor_graph.cpp solver/factor_group_spec.cpp solver/marginalization.cpp
    solver/problem_builder.cpp
    svio/sliding_window_estimator.cpp svio/sliding_window_settings.cpp
    svio/sliding_window_landmarks.cpp svio/sliding_window_measurements.cpp svio/sliding_window_tags.cpp svio/sliding_window_solve.cpp svio/sliding_window_restart.cpp
    svio/svio_health.cpp svio/svio_odometry.cpp
    svio/visual_inertial_initializer.cpp svio/gyro_bias_alignment.cpp
    tags/atm_estimator.cpp tags/joint_tag_estimator.cpp tags/photometric_tag_refiner.cpp
    tags/tag_search.cpp
    fusion/global_pose_graph.cpp fusion/stream_fusion.cpp
    fmc_svil_pipeline.cpp
  DEPS fmc_factors fmc_frontends)
