// When the window has gone wrong: bounds on its state, a frozen camera, and
// the restarts (from the last healthy keyframe propagated by the IMU, or
// after an IMU gap from vision).
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/svio/sliding_window_internals.hpp"

namespace fmc {

using window_internal::finite_state;

bool SlidingWindowEstimator::diverged(const NavigationState& s) const {
  return !finite_state(s) || s.v_IR.norm() > settings_.max_speed_mps ||
         s.accel_bias.norm() > settings_.max_accel_bias ||
         s.gyro_bias.norm() > settings_.max_gyro_bias;
}

void SlidingWindowEstimator::restart(const NavigationState& state, const FrameFeatures& features,
                                     bool implausible) {
  ++statistics_.reinitializations;
  --statistics_.keyframes;  // start() counts the restart's keyframe again
  restarting_ = true;
  restart_implausible_ = implausible;
  // Landmarks were rejected against the state now found wrong, the near ones
  // first (their errors grow fastest): their tracks are good again.
  rejected_features_.clear();
  start(state, features);
  restarting_ = false;
}

bool SlidingWindowEstimator::camera_frozen(const FrameFeatures& features) const {
  int same = 0;
  for (const TrackedFeature& f : features.features) {
    if (!f.left_normalized) continue;
    const auto it = previous_left_.find(f.id);
    if (it == previous_left_.end() || it->second != *f.left_normalized) return false;
    ++same;
  }
  return same >= kFrozenMinFeatures;
}

void SlidingWindowEstimator::remember_frame(const FrameFeatures& features) {
  previous_left_.clear();
  for (const TrackedFeature& f : features.features)
    if (f.left_normalized) previous_left_.emplace(f.id, *f.left_normalized);
}

NavigationState SlidingWindowEstimator::restart_state(const NavigationState& predicted,
                                                      const ImuPreintegrator& since_keyframe,
                                                      TimeNs t) const {
  // IMU propagation through the gap: from the last healthy keyframe over the
  // keyframes since, at its biases; its gravity direction and biases are the
  // last the window held well. Without one, the last keyframe's prediction.
  NavigationState s = predicted;
  if (healthy_propagated_ && last_healthy_ &&
      ns_to_seconds(t - last_healthy_->t) <= settings_.health.max_propagation_s) {
    const NavigationState h = propagate(*healthy_propagated_, since_keyframe);
    if (finite_state(h) && h.v_IR.norm() < settings_.max_speed_mps) s = h;
  }
  if (!finite_state(s) || s.v_IR.norm() >= settings_.max_speed_mps) {
    // Carried forward at the last good velocity (or at rest).
    s = last_good_;
    const double since_good_s = ns_to_seconds(t - last_good_.t);
    if (last_good_.v_IR.norm() < 0.5 * settings_.max_speed_mps) {
      s.T_IR_imu.p += last_good_.v_IR * since_good_s;
    } else {
      s.v_IR.setZero();
    }
    if (predicted.T_IR_imu.q.coeffs().allFinite()) s.T_IR_imu.q = predicted.T_IR_imu.q;
  }
  s.t = t;
  const NavigationState& biases = last_healthy_ ? *last_healthy_ : last_good_;
  s.accel_bias = biases.accel_bias;
  s.gyro_bias = biases.gyro_bias;
  if (s.accel_bias.norm() > 0.5 * settings_.max_accel_bias ||
      s.gyro_bias.norm() > 0.5 * settings_.max_gyro_bias) {
    s.accel_bias = first_start_.accel_bias;
    s.gyro_bias = first_start_.gyro_bias;
  }
  return s;
}

WindowFrameEstimate SlidingWindowEstimator::restart_after_imu_gap(const FrameFeatures& features,
                                                                  double gap_s) {
  if (frames_.empty()) throw Error("sliding window: restart_after_imu_gap before start");
  remember_frame(features);
  NavigationState guess = frames_.back()->state();
  guess.t = features.t;
  auto vision = std::make_unique<Frame>();
  vision->set(guess);
  WindowFrameEstimate estimate = track(vision.get(), features, false);
  statistics_.tracking_s += estimate.solve_time_s;
  const bool placed =
      estimate.landmarks_used >= settings_.health.min_tracked_landmarks &&
      finite_state(estimate.state) &&
      estimate.signals.frame.observations.fraction() <= settings_.health.degraded_outlier_fraction;
  NavigationState from = last_healthy_.value_or(last_good_);
  from.t = features.t;
  from.T_IR_imu = placed ? estimate.state.T_IR_imu : guess.T_IR_imu;
  from.v_IR = last_good_.v_IR;
  restart_velocity_sigma_ = kRestartVelocitySigma;
  ++statistics_.health_restarts;
  // Unplaced, the attitude is the last keyframe's: tilt and biases get the
  // wide priors of a state beyond its bounds.
  restart(from, features, !placed);
  monitor_.reset();
  last_restart_t_ = features.t;
  char reason[96];
  std::snprintf(reason, sizeof reason, "IMU gap of %.2f s%s", gap_s,
                placed ? "" : " (vision lost too: pose held)");
  estimate.verdict = SvioHealthVerdict{SvioHealth::kDiverged, reason};
  estimate.state = from;
  estimate.keyframe = true;
  estimate.reinitialized = true;
  estimate.rebuilt = false;
  last_good_ = frames_.back()->state();
  last_healthy_ = healthy_propagated_ = last_good_;
  return estimate;
}

}  // namespace fmc
