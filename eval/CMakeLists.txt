fmc_add_library(fmc_eval
  SOURCES trajectory_metrics.cpp
  DEPS fmc_core)
