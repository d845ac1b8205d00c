#include "frontends/stationary_initializer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/error.hpp"

namespace fmc {

namespace {

std::string format(const char* fmt, double a, double b = 0.0) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, fmt, a, b);
  return buffer;
}

}  // namespace

Eigen::Quaterniond ir_attitude_from_up(const Eigen::Vector3d& up_in_imu) {
  // Rotate up onto +z, then take out the yaw of the IMU's z axis.
  const Eigen::Quaterniond tilt =
      Eigen::Quaterniond::FromTwoVectors(up_in_imu, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d forward = tilt * Eigen::Vector3d::UnitZ();
  const double yaw = std::atan2(forward.y(), forward.x());
  return (Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()) * tilt).normalized();
}

StationaryInitSettings read_stationary_init_settings(const ConfigNode& n) {
  // `mode` and `dynamic` are SVIO's choice of start (graph/svio/svio_odometry.hpp).
  n.expect_keys({"mode", "dynamic", "window_s", "gravity", "gravity_tolerance", "max_rate",
                 "segment_s", "segment_rate_tolerance", "segment_accel_tolerance",
                 "max_track_motion_px", "min_tracks"});
  StationaryInitSettings s;
  const auto positive = [&](const char* key, double* value) {
    *value = n.get_or(key, *value);
    if (!(*value > 0.0)) n[key].fail("must be positive");
  };
  positive("window_s", &s.window_s);
  positive("gravity", &s.gravity);
  positive("gravity_tolerance", &s.gravity_tolerance);
  positive("max_rate", &s.max_rate);
  positive("segment_s", &s.segment_s);
  if (s.segment_s > s.window_s) n["segment_s"].fail("must not exceed window_s");
  positive("segment_rate_tolerance", &s.segment_rate_tolerance);
  positive("segment_accel_tolerance", &s.segment_accel_tolerance);
  positive("max_track_motion_px", &s.max_track_motion_px);
  s.min_tracks = n.get_or("min_tracks", s.min_tracks);
  if (s.min_tracks < 1) n["min_tracks"].fail("must be at least 1");
  return s;
}

std::string describe(const StationaryInit& init) {
  const std::string evidence = init.tracks > 0 ? std::to_string(init.tracks) + " tracks within " +
                                                     format("%.2f px", init.track_motion_px)
                                               : "no image evidence";
  const Eigen::Vector3d up = init.mean_specific_force.normalized();
  char buffer[256];
  std::snprintf(buffer, sizeof buffer,
                "started stationary (%d IMU samples at rest, %s); gyro bias (%.4f, %.4f, %.4f) "
                "rad/s, specific force %.3f m/s^2, up (%.3f, %.3f, %.3f) in the IMU frame",
                init.samples, evidence.c_str(), init.gyro_bias.x(), init.gyro_bias.y(),
                init.gyro_bias.z(), init.mean_specific_force.norm(), up.x(), up.y(), up.z());
  return buffer;
}

StationaryInitializer::StationaryInitializer(const StationaryInitSettings& settings)
    : settings_(settings) {}

void StationaryInitializer::add_frame(TimeNs t,
                                      const std::map<long, Eigen::Vector2d>& left_tracks) {
  frames_.emplace_back(t, left_tracks);
  // Kept: the frames of the IMU window, and the one before it.
  const TimeNs span = static_cast<TimeNs>(settings_.window_s * 1e9);
  while (frames_.size() > 2 && frames_[1].first < t - span) frames_.pop_front();
}

std::optional<StationaryInitializer::ImageEvidence> StationaryInitializer::image_evidence(
    TimeNs from, TimeNs to) const {
  // The window's first frame is the reference; each later frame's view moved
  // by the median displacement of the tracks it shares with the reference
  // (the median: a few tracks sliding on an edge are not the camera moving).
  auto first =
      std::find_if(frames_.begin(), frames_.end(), [&](const auto& f) { return f.first >= from; });
  if (first == frames_.end() || first->first > to) return std::nullopt;
  ImageEvidence evidence{static_cast<int>(first->second.size()), 0.0};
  std::vector<double> d;
  for (auto f = std::next(first); f != frames_.end() && f->first <= to; ++f) {
    d.clear();
    for (const auto& [id, p] : f->second) {
      const auto at_first = first->second.find(id);
      if (at_first != first->second.end()) d.push_back((p - at_first->second).norm());
    }
    evidence.tracks = std::min(evidence.tracks, static_cast<int>(d.size()));
    if (static_cast<int>(d.size()) < settings_.min_tracks) return std::nullopt;
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    evidence.motion_px = std::max(evidence.motion_px, d[d.size() / 2]);
  }
  if (evidence.tracks < settings_.min_tracks) return std::nullopt;
  return evidence;
}

std::string StationaryInitializer::imu_motion() const {
  const double n = static_cast<double>(window_.size());
  Eigen::Vector3d mean_w = Eigen::Vector3d::Zero(), mean_a = Eigen::Vector3d::Zero();
  for (const auto& s : window_) {
    mean_w += s.gyro / n;
    mean_a += s.accel / n;
  }
  if (std::abs(mean_a.norm() - settings_.gravity) > settings_.gravity_tolerance)
    return format("mean specific force %.2f m/s^2, not g", mean_a.norm());
  if (mean_w.norm() > settings_.max_rate)
    return format("mean rate %.3f rad/s above max_rate", mean_w.norm());
  // Segment means against the window's: vibration averages out, motion does not.
  const TimeNs segment = static_cast<TimeNs>(settings_.segment_s * 1e9);
  for (auto begin = window_.begin(); begin != window_.end();) {
    Eigen::Vector3d w = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::Zero();
    int count = 0;
    auto end = begin;
    for (; end != window_.end() && end->t - begin->t < segment; ++end, ++count) {
      w += end->gyro;
      a += end->accel;
    }
    if (end == window_.end() && end[-1].t - begin->t < segment / 2) break;  // a short tail
    const double dw = (w / count - mean_w).norm(), da = (a / count - mean_a).norm();
    if (dw > settings_.segment_rate_tolerance)
      return format("a segment's mean rate %.3f rad/s off the window's", dw);
    if (da > settings_.segment_accel_tolerance)
      return format("a segment's mean specific force %.2f m/s^2 off the window's", da);
    begin = end;
  }
  return {};
}

std::optional<StationaryInit> StationaryInitializer::add(const ImuSample& sample) {
  if (!sample.gyro.allFinite() || !sample.accel.allFinite())
    throw InputError("IMU sample at " + std::to_string(sample.t) + " ns is not finite");
  window_.push_back(sample);
  const TimeNs span = static_cast<TimeNs>(settings_.window_s * 1e9);
  while (window_.size() > 1 && window_.back().t - window_.front().t > span) window_.pop_front();
  if (window_.back().t - window_.front().t < span * 0.99) return std::nullopt;
  why_moving_ = imu_motion();
  const std::optional<ImageEvidence> image = image_evidence(window_.front().t, window_.back().t);
  if (why_moving_.empty() && image && image->motion_px > settings_.max_track_motion_px)
    why_moving_ = format("tracks moved %.2f px (median of %.0f)", image->motion_px, image->tracks);
  if (!why_moving_.empty()) return std::nullopt;
  const double n = static_cast<double>(window_.size());
  StationaryInit out;
  for (const auto& s : window_) {
    out.gyro_bias += s.gyro / n;
    out.mean_specific_force += s.accel / n;
  }
  out.t = window_.back().t;
  out.samples = static_cast<int>(window_.size());
  if (image) {
    out.tracks = image->tracks;
    out.track_motion_px = image->motion_px;
  }
  // At rest the accelerometer reads R^T g e_z: its mean is up in the IMU frame.
  out.q_IR_imu = ir_attitude_from_up(out.mean_specific_force);
  return out;
}

}  // namespace fmc
