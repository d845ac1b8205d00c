// The SVIO window's health, judged every frame from signals that need no
// ground truth (experiments/robustness/findings.md has the failures they were
// drawn from):
//   ok        the window is constrained by vision as designed;
//   degraded  vision holds the state weakly (few landmarks, few near ones,
//             many observations off): the estimate goes on, flagged; when the
//             window's landmarks stop explaining the images it is rebuilt;
//   diverged  the state is wrong (vision and the IMU contradict it, it left
//             its bounds); the window restarts (SlidingWindowEstimator) and
//             the fusion does not trust the motion across it.
#pragma once

#include <optional>
#include <string>

#include "core/config.hpp"

namespace fmc {

enum class SvioHealth { kOk, kDegraded, kDiverged };
std::string to_string(SvioHealth health);

// Observations through the outlier gate: how many were measured, how many missed.
struct GateCount {
  int checked = 0, rejected = 0;
  // The rejected share (0 without any).
  double fraction() const { return checked > 0 ? static_cast<double>(rejected) / checked : 0.0; }
};

// What the window reports of every frame, from the frame's motion-only solve.
struct FrameSignals {
  int tracked_landmarks = 0;   // landmarks in the frame's solve
  bool camera_frozen = false;  // the frame repeats the last one (its features unused)
  GateCount observations;      // the frame's own, at its solved pose
  // With most of them off: whether a solve on vision alone (no IMU factor)
  // fits them, i.e. the IMU is what disagrees; then how far vision puts the
  // frame from the state with the IMU, and how far the last restart's
  // velocity spread reaches since it (0: no restart).
  bool vision_only_consistent = false;
  double vision_disagreement_m = 0.0, restart_explains_m = 0.0;
  // |v - v_imu|: the frame's velocity against the IMU's prediction from the
  // last keyframe, and that prediction's standard deviation (the
  // preintegration's velocity block plus the keyframe's own spread).
  double velocity_innovation_mps = 0.0, velocity_innovation_sigma = 0.0;
};

// What a keyframe's window solve adds.
struct SolveSignals {
  int window_landmarks = 0;  // landmarks tying two or more window frames
  int near_landmarks = 0;    // ... of them within health.near_depth_m
  GateCount observations;    // every window observation after the solve
  // Of them, the newest keyframe's: after the solve the landmarks and the
  // poses fit each other, so most of these off means the window cannot
  // reconcile what the camera sees now with what it holds.
  GateCount newest_observations;
  // Mean squared whitened visual residual after the solve (1 when the
  // residuals are at pixel_sigma).
  double reprojection_chi2 = 0.0;
  // Change of the newest keyframe's biases against the previous keyframe's
  // estimate, in units of the random walk expected over the interval plus
  // the start prior's spread (see SlidingWindowEstimator::add_frame).
  double accel_bias_step = 0.0, gyro_bias_step = 0.0;
};

struct WindowSignals {
  FrameSignals frame;
  std::optional<SolveSignals> solve;  // keyframes only
};

struct SvioHealthSettings {
  bool enabled = true;
  // Landmarks in a frame's own solve below which its pose rests on too few
  // points (a pose needs 3; RANSAC and the robust loss need redundancy).
  int min_tracked_landmarks = 15;
  // Landmarks of the window solve that are near enough to observe the
  // translation (and so the velocity): below near_depth_m, fewer than
  // min_near_landmarks is degraded.
  double near_depth_m = 15.0;
  int min_near_landmarks = 8;
  // Tracked landmarks at or below which the frame has lost vision: the IMU
  // alone carries the window (degraded; no restart, which would only lose the
  // velocity and biases the window still holds).
  int lost_tracked_landmarks = 5;
  // The outlier gate measures every observation at the solved state; with
  // a consistent state a 3 sigma gate rejects a few per cent (contour tracks,
  // the tail of KLT). When more than this share fails, the state, not the
  // observations, is wrong: diverged. Above degraded_outlier_fraction: degraded.
  double max_outlier_fraction = 0.5;
  double degraded_outlier_fraction = 0.25;
  int min_checked_observations = 30;
  // The velocity innovation, in its standard deviations, beyond which the
  // frame's solve has left the IMU's prediction (a frozen image, an IMU spike).
  double max_velocity_innovation_sigma = 6.0;
  // Bias steps between solves (in the units of SolveSignals) beyond which
  // the window is degraded (degraded_bias_step) or diverged (max_bias_step).
  double degraded_bias_step = 3.0, max_bias_step = 10.0;
  // A restart propagates the last ok keyframe by the IMU when it is at most
  // this old: at the start prior's accelerometer-bias spread (0.05 m/s^2) the
  // position error grows as 0.5 b t^2, 0.6 m in 5 s; older, the last
  // keyframe's own IMU prediction is nearer.
  double max_propagation_s = 5.0;
  // Keyframes after a restart during which a disagreement of vision and the
  // state is degraded, not diverged: the new window's velocity starts from a
  // wide prior and needs keyframes to be observed again (a window's worth);
  // restarting again in between would never let it.
  int restart_grace_keyframes = 10;
  // IMU samples further apart than this are a gap: nothing measured the
  // motion in between, so no preintegration may span it. The frames inside
  // are dropped and the first after it restarts the window from vision
  // (diverged, "IMU gap"); the fusion cuts the chain there. 0.1 s is 20
  // samples lost at 200 Hz, far beyond one late sample.
  double max_imu_gap_s = 0.1;
  // A gap up to this long is bridged instead: the preintegration spans it
  // with the noise densities of motion nothing measured (the drone's unknown
  // acceleration and rate: 1 m/s^2/sqrt(Hz) is a velocity sigma of 0.7 m/s over
  // 0.5 s, 0.3 rad/s/sqrt(Hz) an attitude sigma of 12 deg) and the frames inside
  // are tracked by vision as usual. 0: every gap restarts.
  double max_bridged_imu_gap_s = 1.0;
  double gap_accel_density = 1.0;  // m/s^2/sqrt(Hz)
  double gap_gyro_density = 0.3;   // rad/s/sqrt(Hz)
  // Keyframes in a row whose own observations are mostly off after the
  // window solve before the window is judged wrong (diverged), or, before
  // their solve and with vision alone not fitting them either, before the
  // window is rebuilt.
  int keyframes_off_to_diverge = 2;
  // Whether such a window is rebuilt (false: only flagged). The whole window
  // is renewed, not its landmarks alone (experiments/robustness/findings.md).
  bool rebuild = true;
};

SvioHealthSettings read_svio_health_settings(const ConfigNode& node);

struct SvioHealthVerdict {
  SvioHealth health = SvioHealth::kOk;
  std::string reason;  // the first signal that set it (empty when ok)
  // Diverged because the IMU contradicts well-supported vision: the restart
  // takes its pose from vision, not from the IMU's propagation.
  bool imu_suspect = false;
  // Degraded because the window's landmarks no longer explain what the
  // camera sees: the window is rebuilt from the current tracks at the last
  // ok keyframe's state propagated by the IMU (as a restart, but the state
  // is not known wrong, so the fusion keeps the chain).
  bool rebuild = false;
};

// Turns each frame's signals into a verdict. A keyframe's verdict from its
// window solve holds for the frames up to the next keyframe.
class SvioHealthMonitor {
 public:
  explicit SvioHealthMonitor(SvioHealthSettings settings) : settings_(settings) {}
  SvioHealthVerdict judge(const WindowSignals& signals);
  void reset();  // after a restart: its grace period begins
  const SvioHealthSettings& settings() const { return settings_; }

 private:
  SvioHealthVerdict judge_signals(const WindowSignals& signals);

  SvioHealthSettings settings_;
  SvioHealthVerdict keyframe_verdict_;
  int grace_keyframes_ = 0;  // left of the grace period after a restart
  int keyframes_off_ = 0;    // keyframes in a row mostly off after their solve
  int keyframes_unfit_ = 0;  // ... before their solve, vision alone not fitting either
};

}  // namespace fmc
