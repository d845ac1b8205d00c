// A ROS1 bag as a SensorStream (see ros_bag.hpp).
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/imgproc.hpp>

#include "core/error.hpp"
#include "frontends/bag_stream.hpp"
#include "frontends/ros2_messages.hpp"
#include "frontends/ros_bag.hpp"

namespace fmc {
namespace {

TimeNs stamp_ns(const ros::Time& t) {
  return static_cast<TimeNs>(t.sec) * kNanosecondsPerSecond + t.nsec;
}

// cam0 and cam1 images (decoded to mono8) and IMU samples of a ROS1 bag by
// time. The IMU topic is read first on its own (its small messages in one
// sweep through the bag: interleaved with the images in one view, rosbag
// reloads a chunk per sample where a writer put them apart;
// experiments/bag_read_benchmark/README.md).
class RosBagSensors final : public BagSensorSource {
 public:
  RosBagSensors(const std::string& path, const BagTopics& topics) : path_(path), topics_(topics) {
    imu_ = read_bag_imu(path, topics_.imu);
    try {
      bag_.open(path, rosbag::bagmode::Read);
      for (const std::string* topic : {&topics_.cam0, &topics_.cam1}) {
        rosbag::View one(bag_, rosbag::TopicQuery(*topic));
        if (one.size() == 0) throw InputError(path + ": no messages on topic '" + *topic + "'");
      }
      frames_ = rosbag::View(bag_, rosbag::TopicQuery(topics_.cam0)).size();
      view_ = std::make_unique<rosbag::View>(
          bag_, rosbag::TopicQuery(std::vector<std::string>{topics_.cam0, topics_.cam1}));
      it_ = view_->begin();
    } catch (const ros::Exception& e) {  // BagException and the deserializer's
      throw InputError(ros_bag_error(path, e.what()));
    }
  }

  std::size_t frames() const { return frames_; }

  std::optional<BagSensorMessage> next() override {
    try {
      const bool images_left = it_ != view_->end();
      // The earlier of the next IMU sample and the next image (by record time).
      if (next_imu_ < imu_.size() &&
          (!images_left || imu_[next_imu_].t <= stamp_ns(it_->getTime()))) {
        BagSensorMessage out;
        out.where = path_ + ": topic '" + topics_.imu + "'";
        out.imu = imu_[next_imu_++];
        return out;
      }
      if (!images_left) return std::nullopt;
      const rosbag::MessageInstance& m = *it_;
      BagSensorMessage out;
      out.where = path_ + ": topic '" + m.getTopic() + "'";
      CameraImage image;
      image.camera = m.getTopic() == topics_.cam0 ? 0 : 1;
      image.mono8 = decode_image(m, out.where, &image.t);
      out.image = std::move(image);
      ++it_;
      return out;
    } catch (const ros::Exception& e) {  // BagException and the deserializer's
      throw InputError(ros_bag_error(path_, e.what()));
    }
  }

 private:
  static cv::Mat decode_image(const rosbag::MessageInstance& m, const std::string& where,
                              TimeNs* t) {
    if (const auto raw = m.instantiate<sensor_msgs::Image>()) {
      *t = stamp_ns(raw->header.stamp);
      return raw_image_to_mono8(raw->encoding, raw->height, raw->width, raw->step,
                                raw->is_bigendian != 0, raw->data.data(), raw->data.size(),
                                where + " at " + format_seconds(*t) + " s");
    }
    if (const auto packed = m.instantiate<sensor_msgs::CompressedImage>()) {
      *t = stamp_ns(packed->header.stamp);
      return compressed_image_to_mono8(packed->data.data(), packed->data.size(), packed->format,
                                       where + " at " + format_seconds(*t) + " s");
    }
    throw InputError(where + " carries " + m.getDataType() +
                     ", expected sensor_msgs/Image or sensor_msgs/CompressedImage");
  }

  std::string path_;
  BagTopics topics_;
  rosbag::Bag bag_;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  std::size_t frames_ = 0;
  std::vector<ImuSample> imu_;
  std::size_t next_imu_ = 0;
};

}  // namespace

std::unique_ptr<SensorStream> open_bag_stream(const std::string& path, const BagTopics& topics,
                                              int width, int height) {
  for (const auto* topic : {&topics.cam0, &topics.cam1, &topics.imu}) {
    if (topic->empty())
      throw InputError(path + ": a topic is not named (cam0, cam1 and imu are needed)");
  }
  auto sensors = std::make_unique<RosBagSensors>(path, topics);
  const std::size_t frames = sensors->frames();
  return make_bag_sensor_stream("bag:" + path, std::move(sensors), frames, width, height);
}

}  // namespace fmc
