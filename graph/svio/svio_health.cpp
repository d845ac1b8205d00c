#include "graph/svio/svio_health.hpp"

#include <algorithm>
#include <cmath>

namespace fmc {

std::string to_string(SvioHealth health) {
  switch (health) {
    case SvioHealth::kOk:
      return "ok";
    case SvioHealth::kDegraded:
      return "degraded";
    case SvioHealth::kDiverged:
      return "diverged";
  }
  return "?";
}

SvioHealthSettings read_svio_health_settings(const ConfigNode& n) {
  n.expect_keys({"enabled", "min_tracked_landmarks", "near_depth_m", "min_near_landmarks",
                 "lost_tracked_landmarks", "max_outlier_fraction", "degraded_outlier_fraction",
                 "min_checked_observations", "max_velocity_innovation_sigma", "degraded_bias_step",
                 "max_bias_step", "max_propagation_s", "restart_grace_keyframes", "max_imu_gap_s",
                 "max_bridged_imu_gap_s", "gap_accel_density", "gap_gyro_density",
                 "keyframes_off_to_diverge", "rebuild"});
  SvioHealthSettings s;
  s.enabled = n.get_or("enabled", s.enabled);
  auto count = [&](const char* key, int* value, int least) {
    *value = n.get_or(key, *value);
    if (*value < least) n[key].fail("must be at least " + std::to_string(least));
  };
  auto positive = [&](const char* key, double* value) {
    *value = n.get_or(key, *value);
    if (!(*value > 0.0) || !std::isfinite(*value)) n[key].fail("must be positive and finite");
  };
  auto fraction = [&](const char* key, double* value) {
    *value = n.get_or(key, *value);
    if (!(*value > 0.0 && *value <= 1.0)) n[key].fail("expected a fraction in (0, 1]");
  };
  count("min_tracked_landmarks", &s.min_tracked_landmarks, 0);
  positive("near_depth_m", &s.near_depth_m);
  count("min_near_landmarks", &s.min_near_landmarks, 0);
  count("lost_tracked_landmarks", &s.lost_tracked_landmarks, 0);
  fraction("max_outlier_fraction", &s.max_outlier_fraction);
  fraction("degraded_outlier_fraction", &s.degraded_outlier_fraction);
  if (s.degraded_outlier_fraction > s.max_outlier_fraction)
    n["degraded_outlier_fraction"].fail("must not exceed max_outlier_fraction");
  count("min_checked_observations", &s.min_checked_observations, 1);
  positive("max_velocity_innovation_sigma", &s.max_velocity_innovation_sigma);
  positive("degraded_bias_step", &s.degraded_bias_step);
  positive("max_bias_step", &s.max_bias_step);
  if (s.degraded_bias_step > s.max_bias_step)
    n["degraded_bias_step"].fail("must not exceed max_bias_step");
  positive("max_propagation_s", &s.max_propagation_s);
  positive("max_imu_gap_s", &s.max_imu_gap_s);
  s.max_bridged_imu_gap_s = n.get_or("max_bridged_imu_gap_s", s.max_bridged_imu_gap_s);
  if (!(s.max_bridged_imu_gap_s >= 0.0) || !std::isfinite(s.max_bridged_imu_gap_s))
    n["max_bridged_imu_gap_s"].fail("must be 0 (off) or positive");
  positive("gap_accel_density", &s.gap_accel_density);
  positive("gap_gyro_density", &s.gap_gyro_density);
  count("restart_grace_keyframes", &s.restart_grace_keyframes, 0);
  count("keyframes_off_to_diverge", &s.keyframes_off_to_diverge, 1);
  s.rebuild = n.get_or("rebuild", s.rebuild);
  return s;
}

void SvioHealthMonitor::reset() {
  keyframe_verdict_ = {};
  keyframes_off_ = keyframes_unfit_ = 0;
  grace_keyframes_ = settings_.restart_grace_keyframes;
}

SvioHealthVerdict SvioHealthMonitor::judge(const WindowSignals& s) {
  if (!settings_.enabled) return {};
  SvioHealthVerdict v = judge_signals(s);
  if (s.solve && grace_keyframes_ > 0) --grace_keyframes_;
  // In the grace period only an IMU that vision contradicts by more than the
  // restarted velocity can explain restarts again (a spike lasting on).
  const bool imu_beyond_restart =
      v.imu_suspect && s.frame.vision_disagreement_m > s.frame.restart_explains_m;
  if (v.rebuild && grace_keyframes_ > 0) {
    // A new window needs its keyframes before it can fit the images again.
    v.rebuild = false;
    v.reason = "settling after a restart (" + v.reason + ")";
  }
  if (v.rebuild) v.reason = "window rebuilt: " + v.reason;
  if (v.health == SvioHealth::kDiverged && grace_keyframes_ > 0 && !imu_beyond_restart) {
    v.health = SvioHealth::kDegraded;
    v.reason = "settling after a restart (" + v.reason + ")";
    v.imu_suspect = false;
  }
  return v;
}

SvioHealthVerdict SvioHealthMonitor::judge_signals(const WindowSignals& s) {
  const FrameSignals& f = s.frame;
  const SvioHealthSettings& c = settings_;
  // Diverged: the state is wrong (the majority of observations reject it, its
  // velocity left the IMU's prediction, a bias jumped); degraded: vision holds
  // it weakly or not at all.
  if (f.camera_frozen) return {SvioHealth::kDegraded, "camera frozen (identical frames; IMU only)"};
  // A frame's own observations against the window's landmarks (before any
  // solve of its own): the landmarks' depth errors show there too, 10-40 %
  // beyond the gate in ordinary flight, so most of them off says little
  // unless vision alone fits them, when it is the IMU that is wrong.
  const bool frame_off = f.observations.checked >= c.min_checked_observations &&
                         f.observations.fraction() > c.max_outlier_fraction;
  if (frame_off && f.vision_only_consistent)
    return {SvioHealth::kDiverged, "the IMU contradicts vision (frame observations off)", true};
  // Neither the state nor any pose fits them: the landmarks are what is off.
  // One such keyframe its window solve may set right; two in a row and the
  // window's map no longer explains the images: rebuild it
  // (experiments/robustness/findings.md has the failure this is drawn from).
  if (s.solve) keyframes_unfit_ = frame_off ? keyframes_unfit_ + 1 : 0;
  if (s.solve && frame_off && keyframes_unfit_ >= c.keyframes_off_to_diverge) {
    SvioHealthVerdict v{
        SvioHealth::kDegraded,
        "its landmarks miss " + std::to_string(keyframes_unfit_) + " keyframes in a row"};
    v.rebuild = c.rebuild;
    keyframes_unfit_ = 0;
    return v;
  }
  // After the window solve, the newest keyframe's observations mostly off:
  // the window cannot fit what the camera sees; twice in a row, it is wrong.
  if (const auto& w = s.solve) {
    const bool newest_off = w->newest_observations.checked >= c.min_checked_observations &&
                            w->newest_observations.fraction() > c.max_outlier_fraction;
    keyframes_off_ = newest_off ? keyframes_off_ + 1 : 0;
    if (keyframes_off_ >= c.keyframes_off_to_diverge)
      return {SvioHealth::kDiverged, "the window cannot fit its newest keyframes (" +
                                         std::to_string(keyframes_off_) + " in a row)"};
  }
  if (f.velocity_innovation_sigma > 0.0 &&
      f.velocity_innovation_mps > c.max_velocity_innovation_sigma * f.velocity_innovation_sigma)
    return {SvioHealth::kDiverged, "the IMU contradicts vision (velocity innovation)",
            f.vision_only_consistent};
  if (const auto& w = s.solve) {
    keyframe_verdict_ = {};
    const bool enough = w->observations.checked >= c.min_checked_observations;
    const double bias_step = std::max(w->accel_bias_step, w->gyro_bias_step);
    if (enough && w->observations.fraction() > c.max_outlier_fraction) {
      keyframe_verdict_ = {SvioHealth::kDiverged, "most observations reject the window's state"};
    } else if (bias_step > c.max_bias_step) {
      keyframe_verdict_ = {SvioHealth::kDiverged, "bias jump"};
    } else if (enough && w->observations.fraction() > c.degraded_outlier_fraction) {
      keyframe_verdict_ = {SvioHealth::kDegraded, "many observations off"};
    } else if (bias_step > c.degraded_bias_step) {
      keyframe_verdict_ = {SvioHealth::kDegraded, "bias step"};
    } else if (w->near_landmarks < c.min_near_landmarks) {
      keyframe_verdict_ = {SvioHealth::kDegraded, "few near landmarks (velocity weakly held)"};
    }
    if (keyframe_verdict_.health == SvioHealth::kDiverged) {
      const SvioHealthVerdict v = keyframe_verdict_;
      keyframe_verdict_ = {};  // the restart begins afresh
      return v;
    }
  }
  if (frame_off) return {SvioHealth::kDegraded, "most of the frame's observations off"};
  if (f.tracked_landmarks <= c.lost_tracked_landmarks)
    return {SvioHealth::kDegraded, "vision lost (IMU only)"};
  if (f.tracked_landmarks < c.min_tracked_landmarks)
    return {SvioHealth::kDegraded, "few landmarks tracked"};
  return keyframe_verdict_;
}

}  // namespace fmc
