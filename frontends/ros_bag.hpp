// ROS1 bags through Debian's rosbag_storage (no ROS master): writing a
// simulated flight (sensor_msgs/Image mono8, sensor_msgs/Imu,
// geometry_msgs/PoseStamped) and reading those messages back by topic.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/euroc_layout.hpp"
#include "core/imu_sample.hpp"
#include "frontends/bag_stream.hpp"
#include "frontends/sensor_stream.hpp"

namespace fmc {

class RosBagWriter final : public SensorBagWriter {
 public:
  explicit RosBagWriter(const std::string& path);  // creates/overwrites
  ~RosBagWriter() override;
  RosBagWriter(const RosBagWriter&) = delete;
  RosBagWriter& operator=(const RosBagWriter&) = delete;

  void write_image(const std::string& topic, TimeNs t, const cv::Mat& mono8,
                   const std::string& frame_id) override;
  void write_imu(const std::string& topic, const ImuSample& sample,
                 const std::string& frame_id) override;
  void write_pose(const std::string& topic, TimeNs t, const Pose& pose,
                  const std::string& frame_id) override;
  void close() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The one-line error for a bag rosbag could not read: the bag named, and
// whether it is no bag, cut off before its index (the byte where the index
// should start and where the file ends), unindexed or corrupt, with the fix.
std::string ros_bag_error(const std::string& path, const std::string& rosbag_message);

struct BagImage {
  TimeNs t = 0;
  cv::Mat image;  // mono8
};

// Messages of one topic; a missing topic or a message of another type is an
// error naming the bag and the topic.
std::vector<ImuSample> read_bag_imu(const std::string& path, const std::string& topic);
Trajectory read_bag_poses(const std::string& path, const std::string& topic);
std::vector<BagImage> read_bag_images(const std::string& path, const std::string& topic);
// Every topic with its message type and count, as "topic type count" lines.
std::vector<std::string> list_bag_topics(const std::string& path);

struct BagTopicSummary {
  std::string name, type;
  std::uint64_t count = 0;
  TimeNs first = 0, last = 0;  // record times
};
std::vector<BagTopicSummary> summarize_bag_topics(const std::string& path);

// Every sensor_msgs/Image (as mono8), CompressedImage (decoded to mono8),
// Imu and geometry_msgs/PoseStamped of the bag into `out`, in the bag's
// order at their header stamps; other types are counted in the result.
SkippedMessages copy_bag_sensor_messages(const std::string& path, SensorBagWriter& out);

// A bag as a SensorStream: the IMU read up front, images decoded one stereo
// frame at a time (sensor_msgs/Image mono8, rgb8, bgr8 or
// sensor_msgs/CompressedImage), cam0 and cam1 paired by equal header stamps.
// A missing topic, a truncated bag, an undecodable image or one that is not
// width x height (when given) is an error naming the bag, topic and stamp.
std::unique_ptr<SensorStream> open_bag_stream(const std::string& path, const BagTopics& topics,
                                              int width = 0, int height = 0);

}  // namespace fmc
