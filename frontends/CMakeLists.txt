fmc_add_library(fmc_frontends
  SOURCES euroc_dataset.cpp euroc_stream.cpp ros_bag.cpp tag_detector.cpp tag_pose.cpp
  DEPS fmc_core opencv_core opencv_imgcodecs opencv_calib3d fmc_rosbag apriltag::apriltag)
