#include "frontends/imu_spike_filter.hpp"

#include <algorithm>
#include <cmath>

namespace fmc {

ImuSpikeSettings read_imu_spike_settings(const ConfigNode& node) {
  node.expect_keys({"ratio", "accel_floor_mps2", "gyro_floor_radps"});
  ImuSpikeSettings s;
  s.ratio = node.get_or("ratio", s.ratio);
  if (s.ratio < 0.0 || (s.ratio > 0.0 && s.ratio < 3.0))
    node["ratio"].fail("expected 0 (off) or at least 3 (times the median jump)");
  s.accel_floor_mps2 = node.get_or("accel_floor_mps2", s.accel_floor_mps2);
  if (!(s.accel_floor_mps2 > 0.0)) node["accel_floor_mps2"].fail("must be positive");
  s.gyro_floor_radps = node.get_or("gyro_floor_radps", s.gyro_floor_radps);
  if (!(s.gyro_floor_radps > 0.0)) node["gyro_floor_radps"].fail("must be positive");
  return s;
}

Eigen::Vector3d ImuSpikeFilter::filter(Channel* c, const Eigen::Vector3d& reading, double floor) {
  if (!c->has_last) {
    c->last = reading;
    c->has_last = true;
    return reading;
  }
  const double jump = (reading - c->last).norm();
  // The median jump needs a few samples to mean anything; until then, the floor.
  constexpr std::size_t kMinimum = 50;
  double threshold = floor;
  if (c->count >= kMinimum) {
    const auto begin = scratch_.begin(), end = begin + static_cast<std::ptrdiff_t>(c->count);
    std::copy_n(c->jumps.begin(), c->count, begin);
    const auto median = begin + static_cast<std::ptrdiff_t>(c->count / 2);
    std::nth_element(begin, median, end);
    threshold = std::max(floor, settings_.ratio * *median);
  }
  if (jump > threshold && !c->last_replaced) {
    c->last_replaced = true;
    ++spikes_;
    return c->last;
  }
  c->last_replaced = false;
  c->jumps[c->next] = jump;
  c->next = (c->next + 1) % kWindow;
  c->count = std::min(c->count + 1, kWindow);
  c->last = reading;
  return reading;
}

bool ImuSaturationCounter::clipped(Axis* axis, double value) {
  if (value == axis->last && axis->repeats > 0) {
    ++axis->repeats;
  } else {
    axis->from_start = axis->repeats == 0;
    axis->repeats = 1;
  }
  axis->last = value;
  axis->largest = std::max(axis->largest, std::abs(value));
  return axis->repeats >= 3 && !axis->from_start && std::abs(value) == axis->largest &&
         value != 0.0;
}

bool ImuSaturationCounter::add(const ImuSample& sample) {
  bool any = false;
  for (int i = 0; i < 3; ++i) {
    any |= clipped(&axes_[i], sample.accel[i]);
    any |= clipped(&axes_[3 + i], sample.gyro[i]);
  }
  clipped_ += any;
  return any;
}

ImuSample ImuSpikeFilter::filter(const ImuSample& sample) {
  if (settings_.ratio <= 0.0) return sample;
  ImuSample out = sample;
  out.accel = filter(&accel_, sample.accel, settings_.accel_floor_mps2);
  out.gyro = filter(&gyro_, sample.gyro, settings_.gyro_floor_radps);
  return out;
}

}  // namespace fmc
