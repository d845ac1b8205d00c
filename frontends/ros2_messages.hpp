// The ROS 2 sensor messages a flight needs, in CDR (XCDR1, little or big
// endian; ../shared/reference/ros2/cdr_ros2_notes.md): sensor_msgs/msg/Image,
// CompressedImage and Imu, and geometry_msgs/msg/PoseStamped (ground truth), decoded from and
// encoded to a bag's serialized payload (4-byte encapsulation header, then the fields, each aligned
// to its size from the first byte after the header). A payload shorter than its fields, or of an
// encapsulation other than plain CDR, is an InputError naming `where` (file, topic, time) and the
// field.
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/imu_sample.hpp"
#include "core/pose.hpp"

namespace fmc {

struct Ros2Header {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  std::string frame_id;
  TimeNs stamp() const { return static_cast<TimeNs>(sec) * kNanosecondsPerSecond + nanosec; }
  static Ros2Header at(TimeNs t, std::string frame_id);
};

// Image and CompressedImage keep a view of the payload's pixel bytes: valid
// while the payload is.
struct Ros2Image {
  Ros2Header header;
  std::uint32_t height = 0, width = 0;
  std::string encoding;
  std::uint8_t is_bigendian = 0;
  std::uint32_t step = 0;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

struct Ros2CompressedImage {
  Ros2Header header;
  std::string format;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

struct Ros2Imu {
  Ros2Header header;
  std::array<double, 4> orientation{};  // x, y, z, w
  std::array<double, 9> orientation_covariance{};
  std::array<double, 3> angular_velocity{};
  std::array<double, 9> angular_velocity_covariance{};
  std::array<double, 3> linear_acceleration{};
  std::array<double, 9> linear_acceleration_covariance{};
};

struct Ros2PoseStamped {
  Ros2Header header;
  Pose pose;
};

// Decoders; `consumed` (when given) receives the bytes the fields used,
// header included.
Ros2Image decode_ros2_image(const std::uint8_t* payload, std::size_t size, const std::string& where,
                            std::size_t* consumed = nullptr);
Ros2CompressedImage decode_ros2_compressed_image(const std::uint8_t* payload, std::size_t size,
                                                 const std::string& where,
                                                 std::size_t* consumed = nullptr);
Ros2Imu decode_ros2_imu(const std::uint8_t* payload, std::size_t size, const std::string& where,
                        std::size_t* consumed = nullptr);

Ros2PoseStamped decode_ros2_pose_stamped(const std::uint8_t* payload, std::size_t size,
                                         const std::string& where, std::size_t* consumed = nullptr);

// Little-endian CDR payloads (what ROS 2 publishers write).
std::vector<std::uint8_t> encode_ros2_pose_stamped(const Ros2Header& header, const Pose& pose);
std::vector<std::uint8_t> encode_ros2_image(const Ros2Header& header, const cv::Mat& mono8);
std::vector<std::uint8_t> encode_ros2_imu(const Ros2Header& header, const ImuSample& sample);

// The type name with its /msg/ ("sensor_msgs/Image" from the oldest bags ->
// "sensor_msgs/msg/Image").
std::string ros2_type_name(const std::string& type);

// Raw sensor_msgs Image pixels (ROS1 or ROS 2) as mono8: mono8, mono16 (scaled
// by 1/256), rgb8, bgr8, rgba8, bgra8 converted to grey; another encoding,
// or fewer bytes than step x height, is an InputError naming `where`.
cv::Mat raw_image_to_mono8(const std::string& encoding, std::uint32_t height, std::uint32_t width,
                           std::uint32_t step, bool big_endian, const std::uint8_t* data,
                           std::size_t size, const std::string& where);
cv::Mat ros2_image_to_mono8(const Ros2Image& image, const std::string& where);
// JPEG or PNG (whatever OpenCV decodes; ROS1 or ROS 2 CompressedImage
// bytes) to mono8; undecodable: an InputError naming `where` and the format.
cv::Mat compressed_image_to_mono8(const std::uint8_t* data, std::size_t size,
                                  const std::string& format, const std::string& where);
cv::Mat ros2_compressed_image_to_mono8(const Ros2CompressedImage& image, const std::string& where);

}  // namespace fmc
