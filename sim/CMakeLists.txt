fmc_add_library(fmc_sim
  SOURCES flight_pattern.cpp drift_flight.cpp
  DEPS fmc_core)
