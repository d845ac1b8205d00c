// A ROS1 bag as a SensorStream (see ros_bag.hpp).
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <array>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.hpp"
#include "frontends/ros_bag.hpp"

namespace fmc {
namespace {

TimeNs stamp_ns(const ros::Time& t) {
  return static_cast<TimeNs>(t.sec) * kNanosecondsPerSecond + t.nsec;
}

class BagStream final : public SensorStream {
 public:
  BagStream(const std::string& path, BagTopics topics, int width, int height)
      : path_(path), topics_(std::move(topics)), width_(width), height_(height) {
    imu_ = read_bag_imu(path, topics_.imu);
    for (std::size_t k = 1; k < imu_.size(); ++k) {
      if (imu_[k].t <= imu_[k - 1].t) {
        throw InputError(path + ": topic '" + topics_.imu + "': stamp " +
                         format_seconds(imu_[k].t) + " s does not increase (previous " +
                         format_seconds(imu_[k - 1].t) + " s)");
      }
    }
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
    } catch (const rosbag::BagException& e) {
      throw InputError(path + ": " + e.what());
    }
  }

  std::optional<SensorEvent> next() override {
    if (!frame_ready_) read_frame();
    const bool imu_left = next_imu_ < imu_.size();
    if (!imu_left && !frame_ready_) return std::nullopt;
    SensorEvent e;
    if (imu_left && (!frame_ready_ || imu_[next_imu_].t <= frame_.t)) {
      e.kind = SensorEvent::Kind::kImu;
      e.imu = imu_[next_imu_++];
      return e;
    }
    e.kind = SensorEvent::Kind::kStereo;
    e.stereo = std::move(frame_);
    frame_ready_ = false;
    return e;
  }

  std::size_t stereo_frames() const override { return frames_; }
  std::string name() const override { return "bag:" + path_; }

 private:
  // Reads on until a cam0/cam1 pair of one stamp is complete (frame_ready_).
  void read_frame() {
    try {
      while (!frame_ready_ && it_ != view_->end()) {
        const rosbag::MessageInstance& m = *it_;
        const int camera = m.getTopic() == topics_.cam0 ? 0 : 1;
        TimeNs t = 0;
        cv::Mat image = decode(m, &t);
        ++it_;
        if (t <= last_frame_t_) continue;  // older than a frame already given
        auto& slot = pending_[t];
        slot[camera] = std::move(image);
        if (!slot[0].empty() && !slot[1].empty()) {
          frame_.t = t;
          frame_.left = std::move(slot[0]);
          frame_.right = std::move(slot[1]);
          // Unpaired images older than this frame will never pair.
          pending_.erase(pending_.begin(), std::next(pending_.find(t)));
          last_frame_t_ = t;
          frame_ready_ = true;
        }
      }
    } catch (const rosbag::BagException& e) {
      throw InputError(path_ + ": " + e.what() + " (truncated or corrupt bag?)");
    }
  }

  cv::Mat decode(const rosbag::MessageInstance& m, TimeNs* t) const {
    const std::string where = path_ + ": topic '" + m.getTopic() + "'";
    cv::Mat gray;
    if (const auto raw = m.instantiate<sensor_msgs::Image>()) {
      *t = stamp_ns(raw->header.stamp);
      const std::string& enc = raw->encoding;
      const int channels = enc == "mono8" ? 1 : (enc == "rgb8" || enc == "bgr8") ? 3 : 0;
      if (channels == 0) {
        throw InputError(where + ": encoding " + enc + " at " + format_seconds(*t) +
                         " s (expected mono8, rgb8 or bgr8)");
      }
      if (raw->step < raw->width * channels ||
          raw->data.size() < static_cast<std::size_t>(raw->step) * raw->height) {
        throw InputError(where + ": truncated image at " + format_seconds(*t) + " s");
      }
      const cv::Mat view(static_cast<int>(raw->height), static_cast<int>(raw->width),
                         channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<uint8_t*>(raw->data.data()),
                         raw->step);
      if (channels == 1)
        gray = view.clone();
      else
        cv::cvtColor(view, gray, enc == "rgb8" ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
    } else if (const auto packed = m.instantiate<sensor_msgs::CompressedImage>()) {
      *t = stamp_ns(packed->header.stamp);
      gray = cv::imdecode(packed->data, cv::IMREAD_GRAYSCALE);
      if (gray.empty())
        throw InputError(where + ": undecodable " + packed->format + " image at " +
                         format_seconds(*t) + " s");
    } else {
      throw InputError(where + " carries " + m.getDataType() +
                       ", expected sensor_msgs/Image or sensor_msgs/CompressedImage");
    }
    if ((width_ > 0 && gray.cols != width_) || (height_ > 0 && gray.rows != height_)) {
      throw InputError(where + ": image at " + format_seconds(*t) + " s is " +
                       std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                       ", the calibration says " + std::to_string(width_) + "x" +
                       std::to_string(height_));
    }
    return gray;
  }

  std::string path_;
  BagTopics topics_;
  int width_, height_;
  std::vector<ImuSample> imu_;
  std::size_t next_imu_ = 0;
  rosbag::Bag bag_;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  std::size_t frames_ = 0;
  std::map<TimeNs, std::array<cv::Mat, 2>> pending_;
  StereoFrame frame_;
  bool frame_ready_ = false;
  TimeNs last_frame_t_ = std::numeric_limits<TimeNs>::min();
};

}  // namespace

std::unique_ptr<SensorStream> open_bag_stream(const std::string& path, const BagTopics& topics,
                                              int width, int height) {
  for (const auto* topic : {&topics.cam0, &topics.cam1, &topics.imu}) {
    if (topic->empty())
      throw InputError(path + ": a topic is not named (cam0, cam1 and imu are needed)");
  }
  return std::make_unique<BagStream>(path, topics, width, height);
}

}  // namespace fmc
