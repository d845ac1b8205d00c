fmc_add_library(fmc_sim
  SOURCES flight_pattern.cpp flight_path.cpp imu_simulator.cpp euroc_writer.cpp drift_flight.cpp
  DEPS fmc_core)
