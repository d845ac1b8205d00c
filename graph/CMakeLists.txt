fmc_add_library(fmc_graph
  SOURCES factor_graph.cpp global_pose_graph.cpp stream_fusion.cpp
  DEPS fmc_factors)
