// A small in-memory SensorStream for tests: IMU and uniform frames in stamp
// order, as a recorded flight delivers them.
#pragma once

#include <deque>
#include <opencv2/core.hpp>

#include "frontends/sensor_stream.hpp"

namespace fmc::test {

constexpr TimeNs kEpoch = 1'000'000'000'000LL;
constexpr TimeNs kImuPeriod = 5'000'000;     // 200 Hz
constexpr TimeNs kFramePeriod = 33'333'333;  // 30 Hz

// IMU at 200 Hz (at rest but for a constant rate and force) and frames at
// 30 Hz of width x height for `seconds`; frame k's pixels are all
// k % 200 + 20 (so a frame can be told by its pixels).
class SyntheticStream final : public SensorStream {
 public:
  explicit SyntheticStream(double seconds, int width = 64, int height = 48) {
    const TimeNs end = kEpoch + static_cast<TimeNs>(seconds * 1e9);
    // Frames while at least half a period is left: seconds * 30 of them.
    const TimeNs frames_end = end - kFramePeriod / 2;
    TimeNs imu = kEpoch, frame = kEpoch;
    int k = 0;
    while (imu < end || frame < frames_end) {
      SensorEvent e;
      if (imu < end && (imu <= frame || frame >= frames_end)) {
        e.kind = SensorEvent::Kind::kImu;
        e.imu.t = imu;
        e.imu.accel = Eigen::Vector3d(0.5, -0.2, 9.81);
        e.imu.gyro = Eigen::Vector3d(0.01, 0.02, -0.3);
        imu += kImuPeriod;
      } else {
        e.kind = SensorEvent::Kind::kStereo;
        e.stereo.t = frame;
        e.stereo.left = cv::Mat(height, width, CV_8UC1, cv::Scalar(k % 200 + 20));
        e.stereo.right = e.stereo.left.clone();
        frame += kFramePeriod;
        ++k;
      }
      events_.push_back(e);
    }
    frames_ = static_cast<std::size_t>(k);
  }
  std::optional<SensorEvent> next() override {
    if (events_.empty()) return std::nullopt;
    SensorEvent e = events_.front();
    events_.pop_front();
    return e;
  }
  std::size_t stereo_frames() const override { return frames_; }
  std::string name() const override { return "synthetic"; }

 private:
  std::deque<SensorEvent> events_;
  std::size_t frames_ = 0;
};

}  // namespace fmc::test
