#include "frontends/bag_stream.hpp"

#include <array>
#include <deque>
#include <limits>
#include <map>

#include "core/error.hpp"

namespace fmc {
namespace {

class BagSensorStream final : public SensorStream {
 public:
  BagSensorStream(std::string name, std::unique_ptr<BagSensorSource> source, std::size_t frames,
                  int width, int height)
      : name_(std::move(name)),
        source_(std::move(source)),
        frames_(frames),
        width_(width),
        height_(height) {}

  std::optional<SensorEvent> next() override {
    while (true) {
      // IMU before a frame of the same stamp; a frame once no sample up to
      // its stamp can follow (one after it was read, or the bag ended).
      if (!imu_.empty() && (ready_.empty() ? ended_ : imu_.front().t <= ready_.front().t)) {
        SensorEvent e;
        e.kind = SensorEvent::Kind::kImu;
        e.imu = imu_.front();
        imu_.pop_front();
        return e;
      }
      if (!ready_.empty() && (ended_ || last_imu_t_ > ready_.front().t)) {
        SensorEvent e;
        e.kind = SensorEvent::Kind::kStereo;
        e.stereo = std::move(ready_.front());
        ready_.pop_front();
        return e;
      }
      if (ended_) return std::nullopt;
      read_one();
    }
  }

  std::size_t stereo_frames() const override { return frames_; }
  std::string name() const override { return name_; }

 private:
  void read_one() {
    std::optional<BagSensorMessage> m = source_->next();
    if (!m) {
      ended_ = true;
      return;
    }
    if (m->imu) {
      if (have_imu_ && m->imu->t <= last_imu_t_)
        throw InputError(m->where + ": stamp " + format_seconds(m->imu->t) +
                         " s does not increase (previous " + format_seconds(last_imu_t_) + " s)");
      have_imu_ = true;
      last_imu_t_ = m->imu->t;
      imu_.push_back(*m->imu);
      return;
    }
    if (!m->image) return;
    CameraImage& image = *m->image;
    if ((width_ > 0 && image.mono8.cols != width_) ||
        (height_ > 0 && image.mono8.rows != height_)) {
      throw InputError(m->where + ": image at " + format_seconds(image.t) + " s is " +
                       std::to_string(image.mono8.cols) + "x" + std::to_string(image.mono8.rows) +
                       ", the calibration says " + std::to_string(width_) + "x" +
                       std::to_string(height_));
    }
    if (image.t <= last_frame_t_) return;  // older than a frame already paired
    auto& slot = pending_[image.t];
    slot[image.camera] = std::move(image.mono8);
    if (slot[0].empty() || slot[1].empty()) return;
    StereoFrame frame;
    frame.t = image.t;
    frame.left = std::move(slot[0]);
    frame.right = std::move(slot[1]);
    // Unpaired images older than this frame will never pair.
    pending_.erase(pending_.begin(), std::next(pending_.find(image.t)));
    last_frame_t_ = frame.t;
    ready_.push_back(std::move(frame));
  }

  std::string name_;
  std::unique_ptr<BagSensorSource> source_;
  std::size_t frames_ = 0;
  int width_, height_;
  std::deque<ImuSample> imu_;
  bool have_imu_ = false, ended_ = false;
  TimeNs last_imu_t_ = std::numeric_limits<TimeNs>::min();
  std::map<TimeNs, std::array<cv::Mat, 2>> pending_;
  std::deque<StereoFrame> ready_;
  TimeNs last_frame_t_ = std::numeric_limits<TimeNs>::min();
};

}  // namespace

std::unique_ptr<SensorStream> make_bag_sensor_stream(std::string name,
                                                     std::unique_ptr<BagSensorSource> source,
                                                     std::size_t frames, int width, int height) {
  return std::make_unique<BagSensorStream>(std::move(name), std::move(source), frames, width,
                                           height);
}

}  // namespace fmc
