// A recorded bag (ROS1 or ROS 2) as a SensorStream, read in one pass: its
// IMU samples and camera images come from a BagSensorSource in the bag's order,
// cam0/cam1 images are paired by equal header stamps, and a stereo frame is
// given once the bag has shown an IMU sample after it (or ended), so every
// sample up to the frame's stamp comes first. The IMU's stamps must increase;
// an image that is not width x height (when given) is an error naming where
// it came from.
#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/imu_sample.hpp"
#include "core/pose.hpp"
#include "frontends/sensor_stream.hpp"

namespace fmc {

// The topics a stereo visual-inertial run reads from a bag.
struct BagTopics {
  std::string cam0, cam1, imu;
};

struct CameraImage {
  int camera = 0;  // 0: cam0 (left), 1: cam1
  TimeNs t = 0;    // header stamp
  cv::Mat mono8;
};

// One message of a flight's bag: an image of either camera, or an IMU sample.
struct BagSensorMessage {
  std::optional<CameraImage> image;
  std::optional<ImuSample> imu;
  std::string where;  // "bag: topic '/imu0'" for messages
};

class BagSensorSource {
 public:
  virtual ~BagSensorSource() = default;
  // The next camera or IMU message in the bag's order; nullopt at the end.
  virtual std::optional<BagSensorMessage> next() = 0;
};

// What a flight's bag holds, written the same way to a ROS1 or a ROS 2 bag
// (RosBagWriter, Ros2BagWriter): mono8 images, IMU samples and poses, each
// stamped (header and record) with its time.
class SensorBagWriter {
 public:
  virtual ~SensorBagWriter() = default;
  virtual void write_image(const std::string& topic, TimeNs t, const cv::Mat& mono8,
                           const std::string& frame_id) = 0;
  virtual void write_imu(const std::string& topic, const ImuSample& sample,
                         const std::string& frame_id) = 0;
  virtual void write_pose(const std::string& topic, TimeNs t, const Pose& pose,
                          const std::string& frame_id) = 0;
  // Finishes the bag; throws fmc::Error when it could not be written.
  virtual void close() = 0;
};

// Messages a conversion could not carry, by type.
using SkippedMessages = std::map<std::string, std::uint64_t>;

// `frames` is the number of cam0 images (for progress).
std::unique_ptr<SensorStream> make_bag_sensor_stream(std::string name,
                                                     std::unique_ptr<BagSensorSource> source,
                                                     std::size_t frames, int width, int height);

}  // namespace fmc
