fmc_add_library(fmc_frontends
  SOURCES euroc_dataset.cpp ros_bag.cpp
  DEPS fmc_core opencv_core fmc_rosbag)
