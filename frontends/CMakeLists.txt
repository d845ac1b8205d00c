fmc_add_library(fmc_frontends
  SOURCES euroc_dataset.cpp euroc_stream.cpp ros_bag.cpp
  DEPS fmc_core opencv_core opencv_imgcodecs fmc_rosbag)
