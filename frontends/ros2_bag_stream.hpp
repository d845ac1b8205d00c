// A ROS 2 bag (frontends/rosbag2.hpp) as a SensorStream: the IMU topic
// (sensor_msgs/msg/Imu) read up front, cam0 and cam1 (sensor_msgs/msg/Image
// or CompressedImage) decoded one at a time and paired by header stamps
// (frontends/bag_stream.hpp). A missing topic, a topic of another type, an
// undecodable or wrongly sized image is an error naming the bag and topic.
#pragma once

#include <memory>
#include <string>

#include "core/trajectory_io.hpp"
#include "frontends/bag_stream.hpp"

namespace fmc {

std::unique_ptr<SensorStream> open_ros2_bag_stream(const std::string& path, const BagTopics& topics,
                                                   int width = 0, int height = 0);

// Every sensor_msgs/msg/Image (as mono8), CompressedImage (decoded),
// Imu and geometry_msgs/msg/PoseStamped into `out` at their header stamps;
// other types are counted in the result.
SkippedMessages copy_ros2_bag_sensor_messages(const std::string& path, SensorBagWriter& out);
// Every message of the bag, as serialized, into `out` (types without
// /msg/ get it). Returns the number copied.
class Ros2BagWriter;
std::uint64_t copy_ros2_bag(const std::string& path, Ros2BagWriter& out);

// The geometry_msgs/msg/PoseStamped messages of `topic` (empty when the bag
// has no such topic).
Trajectory read_ros2_bag_poses(const std::string& path, const std::string& topic);

}  // namespace fmc
