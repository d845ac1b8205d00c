#include "frontends/ros2_bag_stream.hpp"

#include "core/error.hpp"
#include "frontends/ros2_messages.hpp"
#include "frontends/rosbag2.hpp"
#include "frontends/rosbag2_writer.hpp"

namespace fmc {
namespace {

const std::string kImage = "sensor_msgs/msg/Image";
const std::string kCompressedImage = "sensor_msgs/msg/CompressedImage";
const std::string kImu = "sensor_msgs/msg/Imu";
const std::string kPoseStamped = "geometry_msgs/msg/PoseStamped";

std::string where(const Ros2Message& m) { return *m.file + ": topic '" + m.topic->name + "'"; }

void expect_type(const Ros2Message& m, const std::vector<std::string>& types) {
  const std::string type = ros2_type_name(m.topic->type);
  for (const std::string& t : types)
    if (type == t) return;
  std::string expected;
  for (const std::string& t : types) expected += (expected.empty() ? "" : " or ") + t;
  throw InputError(where(m) + " carries " + (type.empty() ? "no type" : type) + ", expected " +
                   expected);
}

// An Imu message as a sample (its frame id in `frame_id` when given).
ImuSample to_imu_sample(const Ros2Message& m, std::string* frame_id = nullptr) {
  expect_type(m, {kImu});
  const Ros2Imu decoded = decode_ros2_imu(m.data, m.size, where(m));
  if (frame_id) *frame_id = decoded.header.frame_id;
  ImuSample s;
  s.t = decoded.header.stamp();
  s.gyro = Eigen::Vector3d(decoded.angular_velocity[0], decoded.angular_velocity[1],
                           decoded.angular_velocity[2]);
  s.accel = Eigen::Vector3d(decoded.linear_acceleration[0], decoded.linear_acceleration[1],
                            decoded.linear_acceleration[2]);
  if (!s.gyro.allFinite() || !s.accel.allFinite())
    throw InputError(where(m) + ": non-finite IMU values at " + format_seconds(s.t) + " s");
  return s;
}

// An Image or CompressedImage message as mono8, at its header stamp `t`.
cv::Mat camera_image(const Ros2Message& m, TimeNs* t, std::string* frame_id = nullptr) {
  expect_type(m, {kImage, kCompressedImage});
  const std::string at = where(m);
  if (ros2_type_name(m.topic->type) == kImage) {
    const Ros2Image raw = decode_ros2_image(m.data, m.size, at);
    *t = raw.header.stamp();
    if (frame_id) *frame_id = raw.header.frame_id;
    return ros2_image_to_mono8(raw, at + " at " + format_seconds(*t) + " s");
  }
  const Ros2CompressedImage packed = decode_ros2_compressed_image(m.data, m.size, at);
  *t = packed.header.stamp();
  if (frame_id) *frame_id = packed.header.frame_id;
  return ros2_compressed_image_to_mono8(packed, at + " at " + format_seconds(*t) + " s");
}

// cam0 and cam1 images (decoded to mono8) and IMU samples of a ROS 2 bag in
// its order, in one pass.
class Ros2BagSensors final : public BagSensorSource {
 public:
  Ros2BagSensors(std::unique_ptr<Ros2BagReader> bag, BagTopics topics)
      : bag_(std::move(bag)),
        topics_(std::move(topics)),
        cursor_(bag_->cursor({topics_.cam0, topics_.cam1, topics_.imu})) {}

  std::optional<BagSensorMessage> next() override {
    const std::optional<Ros2Message> m = cursor_->next();
    if (!m) return std::nullopt;
    BagSensorMessage out;
    out.where = where(*m);
    if (m->topic->name == topics_.imu) {
      out.imu = to_imu_sample(*m);
      return out;
    }
    CameraImage image;
    image.camera = m->topic->name == topics_.cam0 ? 0 : 1;
    image.mono8 = camera_image(*m, &image.t);
    out.image = std::move(image);
    return out;
  }

 private:
  std::unique_ptr<Ros2BagReader> bag_;
  BagTopics topics_;
  std::unique_ptr<Ros2MessageCursor> cursor_;
};

}  // namespace

std::unique_ptr<SensorStream> open_ros2_bag_stream(const std::string& path, const BagTopics& topics,
                                                   int width, int height) {
  for (const auto* topic : {&topics.cam0, &topics.cam1, &topics.imu}) {
    if (topic->empty())
      throw InputError(path + ": a topic is not named (cam0, cam1 and imu are needed)");
  }
  auto bag = std::make_unique<Ros2BagReader>(path);
  std::size_t frames = 0;
  bool cam1 = false, imu_topic = false;
  for (const Ros2Topic& t : bag->topics()) {
    if (t.name == topics.cam0) frames += t.message_count;
    cam1 |= t.name == topics.cam1 && t.message_count > 0;
    imu_topic |= t.name == topics.imu && t.message_count > 0;
  }
  for (const auto& [name, present] :
       {std::pair{&topics.cam0, frames > 0}, std::pair{&topics.cam1, cam1},
        std::pair{&topics.imu, imu_topic}})
    if (!present) throw InputError(path + ": no messages on topic '" + *name + "'");
  auto sensors = std::make_unique<Ros2BagSensors>(std::move(bag), topics);
  return make_bag_sensor_stream("ros2:" + path, std::move(sensors), frames, width, height);
}

Trajectory read_ros2_bag_poses(const std::string& path, const std::string& topic) {
  Trajectory out;
  Ros2BagReader(path).messages(
      [&](const Ros2Message& m) {
        expect_type(m, {kPoseStamped});
        const Ros2PoseStamped p = decode_ros2_pose_stamped(m.data, m.size, where(m));
        out.push_back({p.header.stamp(), p.pose});
      },
      {topic});
  return out;
}

SkippedMessages copy_ros2_bag_sensor_messages(const std::string& path, SensorBagWriter& out) {
  SkippedMessages skipped;
  Ros2BagReader(path).messages([&](const Ros2Message& m) {
    const std::string type = ros2_type_name(m.topic->type);
    if (type == kImage || type == kCompressedImage) {
      TimeNs t = 0;
      std::string frame_id;
      const cv::Mat mono8 = camera_image(m, &t, &frame_id);
      out.write_image(m.topic->name, t, mono8, frame_id);
    } else if (type == kImu) {
      std::string frame_id;
      const ImuSample sample = to_imu_sample(m, &frame_id);
      out.write_imu(m.topic->name, sample, frame_id);
    } else if (type == kPoseStamped) {
      const Ros2PoseStamped pose = decode_ros2_pose_stamped(m.data, m.size, where(m));
      out.write_pose(m.topic->name, pose.header.stamp(), pose.pose, pose.header.frame_id);
    } else {
      ++skipped[type.empty() ? "(no type)" : type];
    }
  });
  return skipped;
}

std::uint64_t copy_ros2_bag(const std::string& path, Ros2BagWriter& out) {
  std::uint64_t copied = 0;
  Ros2BagReader(path).messages([&](const Ros2Message& m) {
    out.write(m.topic->name, ros2_type_name(m.topic->type), m.log_time,
              std::vector<std::uint8_t>(m.data, m.data + m.size));
    ++copied;
  });
  return copied;
}

}  // namespace fmc
