fmc_add_library(fmc_sim
  SOURCES drift_flight.cpp
  DEPS fmc_core)
