fmc_add_library(fmc_sim
  SOURCES flight_pattern.cpp flight_path.cpp imu_simulator.cpp euroc_writer.cpp drift_flight.cpp
    bridge_world.cpp bridge_renderer.cpp flight_simulation.cpp simulated_stream.cpp lab_scene.cpp
  DEPS fmc_core fmc_frontends opencv_core opencv_imgproc opencv_imgcodecs apriltag::apriltag)
