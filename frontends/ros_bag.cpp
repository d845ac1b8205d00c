#include "frontends/ros_bag.hpp"

#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <algorithm>
#include <map>

#include "core/error.hpp"
#include "frontends/ros2_messages.hpp"
#include "frontends/ros_bag_format.hpp"

namespace fmc {
namespace {

ros::Time to_ros(TimeNs t) {
  return ros::Time(static_cast<uint32_t>(t / kNanosecondsPerSecond),
                   static_cast<uint32_t>(t % kNanosecondsPerSecond));
}
TimeNs from_ros(const ros::Time& t) {
  return static_cast<TimeNs>(t.sec) * kNanosecondsPerSecond + t.nsec;
}

}  // namespace

std::string ros_bag_error(const std::string& path, const std::string& rosbag_message) {
  try {
    check_ros_bag_structure(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return path + ": corrupt ROS1 bag (rosbag: " + rosbag_message +
         "); `rosbag reindex` rebuilds the index from the chunks written";
}

namespace {

// A bag for reading, its structure checked first (frontends/ros_bag_format.hpp).
void open_for_reading(rosbag::Bag& bag, const std::string& path) {
  check_ros_bag_structure(path);
  bag.open(path, rosbag::bagmode::Read);
}

template <typename Message, typename Visit>
void for_each_message(const std::string& path, const std::string& topic, Visit visit) {
  try {
    rosbag::Bag bag;
    open_for_reading(bag, path);
    rosbag::View view(bag, rosbag::TopicQuery(topic));
    if (view.size() == 0) throw InputError(path + ": no messages on topic '" + topic + "'");
    for (const rosbag::MessageInstance& m : view) {
      const auto message = m.instantiate<Message>();
      if (!message) {
        throw InputError(path + ": topic '" + topic + "' carries " + m.getDataType() +
                         ", expected " + ros::message_traits::DataType<Message>::value());
      }
      visit(*message);
    }
  } catch (const ros::Exception& e) {  // BagException and the deserializer's
    throw InputError(ros_bag_error(path, e.what()));
  }
}

}  // namespace

struct RosBagWriter::Impl {
  rosbag::Bag bag;
  std::string path;
};

RosBagWriter::RosBagWriter(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  try {
    impl_->bag.open(path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw InputError(path + ": cannot write bag: " + e.what());
  }
}

RosBagWriter::~RosBagWriter() {
  try {
    close();
  } catch (...) {
  }
}

void RosBagWriter::close() {
  if (impl_->bag.isOpen()) impl_->bag.close();
}

void RosBagWriter::write_image(const std::string& topic, TimeNs t, const cv::Mat& mono8,
                               const std::string& frame_id) {
  if (mono8.type() != CV_8UC1) throw Error("bag image must be mono8");
  sensor_msgs::Image msg;
  msg.header.stamp = to_ros(t);
  msg.header.frame_id = frame_id;
  msg.height = static_cast<uint32_t>(mono8.rows);
  msg.width = static_cast<uint32_t>(mono8.cols);
  msg.encoding = "mono8";
  msg.step = static_cast<uint32_t>(mono8.cols);
  msg.data.resize(static_cast<std::size_t>(mono8.rows * mono8.cols));
  for (int r = 0; r < mono8.rows; ++r)
    std::copy(mono8.ptr<uint8_t>(r), mono8.ptr<uint8_t>(r) + mono8.cols,
              msg.data.begin() + r * mono8.cols);
  impl_->bag.write(topic, msg.header.stamp, msg);
}

void RosBagWriter::write_imu(const std::string& topic, const ImuSample& s,
                             const std::string& frame_id) {
  sensor_msgs::Imu msg;
  msg.header.stamp = to_ros(s.t);
  msg.header.frame_id = frame_id;
  msg.orientation_covariance[0] = -1.0;  // no orientation estimate
  msg.angular_velocity.x = s.gyro.x();
  msg.angular_velocity.y = s.gyro.y();
  msg.angular_velocity.z = s.gyro.z();
  msg.linear_acceleration.x = s.accel.x();
  msg.linear_acceleration.y = s.accel.y();
  msg.linear_acceleration.z = s.accel.z();
  impl_->bag.write(topic, msg.header.stamp, msg);
}

void RosBagWriter::write_pose(const std::string& topic, TimeNs t, const Pose& pose,
                              const std::string& frame_id) {
  geometry_msgs::PoseStamped msg;
  msg.header.stamp = to_ros(t);
  msg.header.frame_id = frame_id;
  msg.pose.position.x = pose.p.x();
  msg.pose.position.y = pose.p.y();
  msg.pose.position.z = pose.p.z();
  msg.pose.orientation.w = pose.q.w();
  msg.pose.orientation.x = pose.q.x();
  msg.pose.orientation.y = pose.q.y();
  msg.pose.orientation.z = pose.q.z();
  impl_->bag.write(topic, msg.header.stamp, msg);
}

// A sensor_msgs/Imu as a sample; non-finite values are an error naming `where`.
ImuSample imu_sample(const sensor_msgs::Imu& m, const std::string& where) {
  ImuSample s;
  s.t = from_ros(m.header.stamp);
  s.gyro = Eigen::Vector3d(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z);
  s.accel =
      Eigen::Vector3d(m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z);
  if (!s.gyro.allFinite() || !s.accel.allFinite())
    throw InputError(where + ": non-finite IMU values at " + format_seconds(s.t) + " s");
  return s;
}

std::vector<ImuSample> read_bag_imu(const std::string& path, const std::string& topic) {
  std::vector<ImuSample> out;
  for_each_message<sensor_msgs::Imu>(path, topic, [&](const sensor_msgs::Imu& m) {
    out.push_back(imu_sample(m, path + ": topic '" + topic + "'"));
  });
  return out;
}

Trajectory read_bag_poses(const std::string& path, const std::string& topic) {
  Trajectory out;
  for_each_message<geometry_msgs::PoseStamped>(
      path, topic, [&](const geometry_msgs::PoseStamped& m) {
        const auto& p = m.pose.position;
        const auto& q = m.pose.orientation;
        const Eigen::Vector3d position(p.x, p.y, p.z);
        const Eigen::Quaterniond orientation(q.w, q.x, q.y, q.z);
        const TimeNs t = from_ros(m.header.stamp);
        if (const std::string problem = recorded_pose_problem(position, orientation);
            !problem.empty())
          throw InputError(path + ": topic '" + topic + "' at " + format_seconds(t) +
                           " s: " + problem);
        out.push_back({t, Pose(position, orientation)});
      });
  return out;
}

std::vector<BagImage> read_bag_images(const std::string& path, const std::string& topic) {
  std::vector<BagImage> out;
  for_each_message<sensor_msgs::Image>(path, topic, [&](const sensor_msgs::Image& m) {
    if (m.encoding != "mono8")
      throw InputError(path + ": topic '" + topic + "': encoding " + m.encoding +
                       " (expected mono8)");
    if (m.data.size() < static_cast<std::size_t>(m.step) * m.height || m.step < m.width) {
      throw InputError(path + ": topic '" + topic + "': truncated image at " +
                       format_seconds(from_ros(m.header.stamp)) + " s");
    }
    cv::Mat image(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC1);
    for (uint32_t r = 0; r < m.height; ++r)
      std::copy_n(m.data.begin() + r * m.step, m.width, image.ptr<uint8_t>(static_cast<int>(r)));
    out.push_back({from_ros(m.header.stamp), image});
  });
  return out;
}

std::vector<std::string> list_bag_topics(const std::string& path) {
  std::map<std::string, std::pair<std::string, std::size_t>> topics;
  try {
    rosbag::Bag bag;
    open_for_reading(bag, path);
    rosbag::View view(bag);
    for (const rosbag::ConnectionInfo* c : view.getConnections()) {
      rosbag::View one(bag, rosbag::TopicQuery(c->topic));
      topics[c->topic] = {c->datatype, one.size()};
    }
  } catch (const ros::Exception& e) {  // BagException and the deserializer's
    throw InputError(ros_bag_error(path, e.what()));
  }
  std::vector<std::string> out;
  for (const auto& [topic, info] : topics)
    out.push_back(topic + " " + info.first + " " + std::to_string(info.second));
  return out;
}

std::vector<BagTopicSummary> summarize_bag_topics(const std::string& path) {
  std::vector<BagTopicSummary> out;
  try {
    rosbag::Bag bag;
    open_for_reading(bag, path);
    rosbag::View view(bag);
    std::map<std::string, std::string> types;
    for (const rosbag::ConnectionInfo* c : view.getConnections()) types[c->topic] = c->datatype;
    for (const auto& [topic, type] : types) {
      rosbag::View one(bag, rosbag::TopicQuery(topic));
      BagTopicSummary t{topic, type, one.size(), 0, 0};
      if (t.count > 0) {
        t.first = from_ros(one.getBeginTime());
        t.last = from_ros(one.getEndTime());
      }
      out.push_back(t);
    }
  } catch (const ros::Exception& e) {  // BagException and the deserializer's
    throw InputError(ros_bag_error(path, e.what()));
  }
  return out;
}

SkippedMessages copy_bag_sensor_messages(const std::string& path, SensorBagWriter& out) {
  SkippedMessages skipped;
  try {
    rosbag::Bag bag;
    open_for_reading(bag, path);
    for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
      const std::string where = path + ": topic '" + m.getTopic() + "'";
      if (const auto image = m.instantiate<sensor_msgs::Image>()) {
        const TimeNs t = from_ros(image->header.stamp);
        out.write_image(m.getTopic(), t,
                        raw_image_to_mono8(image->encoding, image->height, image->width,
                                           image->step, image->is_bigendian != 0,
                                           image->data.data(), image->data.size(), where),
                        image->header.frame_id);
      } else if (const auto packed = m.instantiate<sensor_msgs::CompressedImage>()) {
        out.write_image(m.getTopic(), from_ros(packed->header.stamp),
                        compressed_image_to_mono8(packed->data.data(), packed->data.size(),
                                                  packed->format, where),
                        packed->header.frame_id);
      } else if (const auto imu = m.instantiate<sensor_msgs::Imu>()) {
        out.write_imu(m.getTopic(), imu_sample(*imu, where), imu->header.frame_id);
      } else if (const auto pose = m.instantiate<geometry_msgs::PoseStamped>()) {
        const auto& p = pose->pose.position;
        const auto& q = pose->pose.orientation;
        out.write_pose(m.getTopic(), from_ros(pose->header.stamp),
                       Pose(Eigen::Vector3d(p.x, p.y, p.z), Eigen::Quaterniond(q.w, q.x, q.y, q.z)),
                       pose->header.frame_id);
      } else {
        ++skipped[m.getDataType()];
      }
    }
  } catch (const ros::Exception& e) {  // BagException and the deserializer's
    throw InputError(ros_bag_error(path, e.what()));
  }
  return skipped;
}

}  // namespace fmc
