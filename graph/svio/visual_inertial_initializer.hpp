// SVIO's dynamic start: when the recording begins in flight (or the rest is
// too short), the state is found from the first span_s of tracks and IMU.
// Stereo gives the structure at true scale, so the visual part is PnP against
// the points triangulated in the first keyframe's left camera C0 (and the
// points each later keyframe adds); then, after VINS-Mono's alignment:
//  1. the gyroscope bias from the keyframes' relative rotations against the
//     preintegrated ones (Eq. 10, graph/svio/gyro_bias_alignment.hpp);
//  2. each keyframe's velocity and gravity, in C0, from the preintegrated
//     position and velocity (Eq. 6-8) between consecutive keyframes k, k+1:
//       p_k+1 - p_k - R_k dp_k = v_k dt + g dt^2 / 2
//       R_k dv_k = v_k+1 - v_k - g dt
//     linear in (v_0 .. v_n, g), solved by least squares; |g| must come out
//     near the configured gravity (the check that vision and IMU agree), is
//     then fixed to it, and the velocities are solved again.
// The accelerometer bias is left to the window (its effect on gravity's
// direction is b_a / g, 0.3 deg for 0.05 m/s^2). The start state is given in
// IR as the stationary start's: z up, origin at the IMU, the yaw of the IMU's
// z axis zero, at the last keyframe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/imu_sample.hpp"
#include "factors/imu_preintegration.hpp"
#include "frontends/frame_features.hpp"
#include "frontends/triangulation.hpp"
#include "graph/svio/sliding_window_estimator.hpp"

namespace fmc {

struct DynamicInitSettings {
  double span_s = 1.5;                // of frames and IMU used
  double keyframe_interval_s = 0.15;  // between the keyframes of the span
  int min_inliers = 20;               // PnP inliers in every keyframe
  double pnp_threshold_px = 2.0;
  // | |g| solved - gravity |: beyond it vision and the IMU disagree (scale,
  // time offset, a wrong extrinsic) and the start is refused.
  double gravity_tolerance = 0.5;  // m/s^2
};

// Reads `svio.initialization.dynamic`.
DynamicInitSettings read_dynamic_init_settings(const ConfigNode& node);

struct DynamicInit {
  TimeNs t = 0;  // the last keyframe: the window's first frame
  Eigen::Quaterniond q_IR_imu = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_IR = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  bool gyro_bias_observable = false;
  // One sigma, from the least-squares residuals.
  double velocity_sigma_mps = 0.0, gravity_direction_sigma_rad = 0.0;
  int keyframes = 0, min_inliers = 0;
  double span_s = 0.0, gravity_solved = 0.0;  // |g| before it was fixed
};

// One line for the log.
std::string describe(const DynamicInit& init);

class VisualInertialInitializer {
 public:
  VisualInertialInitializer(DynamicInitSettings settings, const StereoRig& rig,
                            const StereoTriangulationLimits& limits,
                            const ImuNoiseParameters& noise, unsigned long long seed);
  void add_imu(const ImuSample& sample);
  // A frame at IMU time t, once the IMU has reached t. Returns the start
  // state at this frame when the span before it gives one (with `attempt`
  // false the frame is only collected).
  std::optional<DynamicInit> add_frame(TimeNs t, const FrameFeatures& features,
                                       bool attempt = true);
  // Why the last attempt failed (empty before the first attempt).
  const std::string& why_not() const { return why_not_; }

 private:
  struct Keyframe {
    TimeNs t = 0;
    std::map<long, std::pair<Eigen::Vector2d, std::optional<Eigen::Vector2d>>> observations;
  };
  std::optional<DynamicInit> solve();
  ImuPreintegrator preintegrate(TimeNs from, TimeNs to, const Eigen::Vector3d& gyro_bias) const;

  DynamicInitSettings settings_;
  StereoRig rig_;
  Pose T_right_left_;
  StereoTriangulationLimits limits_;
  ImuNoiseParameters noise_;
  unsigned long long seed_;
  std::deque<ImuSample> imu_;
  std::deque<Keyframe> keyframes_;
  std::string why_not_;
};

}  // namespace fmc
