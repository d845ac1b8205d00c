fmc_add_library(fmc_core
  SOURCES time.cpp so3.cpp pose.cpp pose_manifold.cpp camera_model.cpp config.cpp config_values.cpp calibration.cpp euroc_calibration.cpp tag_map.cpp trajectory_io.cpp output_file.cpp delimited_file.cpp crc32.cpp order_statistic.cpp
  DEPS Eigen3::Eigen Ceres::ceres yaml-cpp ZLIB::ZLIB)
