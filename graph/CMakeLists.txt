fmc_add_library(fmc_graph
  SOURCES factor_graph.cpp global_pose_graph.cpp stream_fusion.cpp joint_tag_estimator.cpp atm_estimator.cpp tag_search.cpp
    photometric_tag_refiner.cpp
    marginalization.cpp gyro_bias_alignment.cpp sliding_window_estimator.cpp svio_health.cpp
    svio_odometry.cpp visual_inertial_initializer.cpp
    fmc_svil_pipeline.cpp
  DEPS fmc_factors fmc_frontends)
