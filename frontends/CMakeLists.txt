fmc_add_library(fmc_frontends
  SOURCES sensor_stream.cpp bag_stream.cpp mcap.cpp mcap_summary.cpp mcap_writer.cpp rosbag2.cpp rosbag2_writer.cpp ros2_messages.cpp ros2_bag_stream.cpp euroc_dataset.cpp euroc_stream.cpp image_decoder.cpp ros_bag.cpp ros_bag_format.cpp ros_bag_stream.cpp tag_detector.cpp tag_edge_refiner.cpp tag_pose.cpp
    tag36h11_pattern.cpp
    stereo_klt_tracker.cpp klt_tracker_settings.cpp stereo_epipolar.cpp stationary_initializer.cpp pnp.cpp triangulation.cpp imu_spike_filter.cpp
  DEPS fmc_core opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_video fmc_rosbag
    apriltag::apriltag PkgConfig::ZSTD PkgConfig::LZ4 PkgConfig::SQLITE3 PkgConfig::DEFLATE)
