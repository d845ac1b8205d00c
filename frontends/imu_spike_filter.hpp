// The IMU stream's input checks. Single-sample IMU spikes held out (a bad bus read, an electrical
// glitch: one sample far off, the next one back). A reading (the accelerometer's or the gyro's,
// each on its own) that jumps from the last one by more than max(floor, ratio x the median jump
// over the last second) is replaced by the last one, unless the reading before was replaced
// already: then the jump has lasted two samples and is a real step. Causal, no delay; a clean
// stream passes unchanged. Why 25 and the floors: docs/decisions/imu_spike_filter.md.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>

#include "core/config.hpp"
#include "core/imu_sample.hpp"

namespace fmc {

struct ImuSpikeSettings {
  double ratio = 25.0;  // 0: off
  double accel_floor_mps2 = 5.0;
  double gyro_floor_radps = 0.5;
};

// `svio.imu_spikes` ({ratio, accel_floor_mps2, gyro_floor_radps}).
ImuSpikeSettings read_imu_spike_settings(const ConfigNode& node);

// Saturation counted (not repaired: what the sensor did not measure is lost):
// a reading whose axis holds its largest magnitude so far, exactly, for the
// third sample in a row, after other values, is clipped at the sensor's
// range (a noisy sensor never repeats its extreme value; EuRoC's IMU streams
// give none).
class ImuSaturationCounter {
 public:
  // Whether the sample has a clipped axis.
  bool add(const ImuSample& sample);
  long clipped() const { return clipped_; }  // samples with a clipped axis

 private:
  struct Axis {
    double largest = 0.0, last = 0.0;
    int repeats = 0;         // samples in a row at `last`
    bool from_start = true;  // no other value yet (a noise-free constant is no clipping)
  };
  static bool clipped(Axis* axis, double value);
  Axis axes_[6];
  long clipped_ = 0;
};

class ImuSpikeFilter {
 public:
  explicit ImuSpikeFilter(ImuSpikeSettings settings = {}) : settings_(settings) {}
  // The sample with a spiking reading replaced by the last one.
  ImuSample filter(const ImuSample& sample);
  long spikes() const { return spikes_; }  // readings replaced

 private:
  static constexpr std::size_t kWindow = 200;  // jumps kept (1 s at 200 Hz)
  // One sensor's recent jumps (a ring: no allocation per sample) and its last reading.
  struct Channel {
    std::array<double, kWindow> jumps{};
    std::size_t count = 0, next = 0;  // jumps held; where the next one goes
    Eigen::Vector3d last = Eigen::Vector3d::Zero();
    bool has_last = false, last_replaced = false;
  };
  Eigen::Vector3d filter(Channel* channel, const Eigen::Vector3d& reading, double floor);

  ImuSpikeSettings settings_;
  Channel accel_, gyro_;
  std::array<double, kWindow> scratch_{};  // the median's partial sort
  long spikes_ = 0;
};

}  // namespace fmc
