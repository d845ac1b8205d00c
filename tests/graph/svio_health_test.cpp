// The health monitor's rules on hand-made signals, and its YAML section.
#include "graph/svio/svio_health.hpp"

#include <gtest/gtest.h>

#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

// A keyframe of a well-held window: 120 landmarks, 40 near, 2 % off.
WindowSignals healthy_keyframe() {
  WindowSignals s;
  s.frame.tracked_landmarks = 120;
  s.frame.velocity_innovation_mps = 0.01;
  s.frame.velocity_innovation_sigma = 0.05;
  s.frame.observations = {240, 4};
  SolveSignals w;
  w.window_landmarks = 120;
  w.near_landmarks = 40;
  w.observations = {1000, 20};
  w.newest_observations = {100, 2};
  s.solve = w;
  return s;
}

TEST(SvioHealthMonitor, AWellHeldWindowIsOk) {
  SvioHealthMonitor monitor{SvioHealthSettings{}};
  const SvioHealthVerdict v = monitor.judge(healthy_keyframe());
  EXPECT_EQ(v.health, SvioHealth::kOk);
  EXPECT_TRUE(v.reason.empty());
}

TEST(SvioHealthMonitor, MostObservationsOffIsDivergedAndSaysWhichSensor) {
  SvioHealthMonitor monitor{SvioHealthSettings{}};
  WindowSignals s = healthy_keyframe();
  s.frame.observations.rejected = 200;  // of 240
  // The landmarks disagree too: degraded at the first keyframe (its window
  // solve may set it right); when the next one is off as well the window is
  // rebuilt (degraded: the state is not known wrong).
  const SvioHealthVerdict first = monitor.judge(s);
  EXPECT_EQ(first.health, SvioHealth::kDegraded);
  EXPECT_FALSE(first.rebuild);
  const SvioHealthVerdict second = monitor.judge(s);
  EXPECT_EQ(second.health, SvioHealth::kDegraded);
  EXPECT_TRUE(second.rebuild);
  EXPECT_FALSE(second.imu_suspect);
  // Not again within the grace period of a restart or rebuild: the new
  // window needs its keyframes first.
  monitor.reset();
  EXPECT_FALSE(monitor.judge(s).rebuild);
  const SvioHealthVerdict settling = monitor.judge(s);
  EXPECT_FALSE(settling.rebuild);
  EXPECT_NE(settling.reason.find("settling"), std::string::npos) << settling.reason;
  // After its solve the newest keyframe still mostly off, twice: diverged.
  SvioHealthMonitor unfit{SvioHealthSettings{}};
  WindowSignals solved = healthy_keyframe();
  solved.solve->newest_observations = {100, 70};
  EXPECT_EQ(unfit.judge(solved).health, SvioHealth::kOk);
  EXPECT_EQ(unfit.judge(solved).health, SvioHealth::kDiverged);
  SvioHealthMonitor fresh{SvioHealthSettings{}};
  s.frame.vision_only_consistent = true;  // vision alone fits them: the IMU is wrong, at once
  EXPECT_EQ(fresh.judge(s).health, SvioHealth::kDiverged);
  EXPECT_TRUE(fresh.judge(s).imu_suspect);
  // After a restart (its grace period) only when vision puts the frame
  // beyond the restarted velocity's reach.
  fresh.reset();
  s.frame.vision_disagreement_m = 0.05;
  s.frame.restart_explains_m = 0.1;
  EXPECT_EQ(fresh.judge(s).health, SvioHealth::kDegraded);
  s.frame.vision_disagreement_m = 0.3;
  EXPECT_EQ(fresh.judge(s).health, SvioHealth::kDiverged);
  // Too few observations to tell: not a verdict on the state.
  s.frame.observations = {20, 18};
  EXPECT_NE(monitor.judge(s).health, SvioHealth::kDiverged);
}

TEST(SvioHealthMonitor, TheWindowSolveSetsTheVerdictUntilTheNextKeyframe) {
  SvioHealthMonitor monitor{SvioHealthSettings{}};
  WindowSignals s = healthy_keyframe();
  s.solve->near_landmarks = 3;
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDegraded);
  WindowSignals frame = healthy_keyframe();
  frame.solve.reset();  // a frame between keyframes keeps the keyframe's verdict
  EXPECT_EQ(monitor.judge(frame).health, SvioHealth::kDegraded);
  EXPECT_EQ(monitor.judge(healthy_keyframe()).health, SvioHealth::kOk);
  // Half the window's observations off: degraded at a quarter, diverged past half.
  s = healthy_keyframe();
  s.solve->observations.rejected = 300;
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDegraded);
  s.solve->observations.rejected = 600;
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDiverged);
}

TEST(SvioHealthMonitor, VisionLostAndAFrozenCameraAreDegradedNotDiverged) {
  SvioHealthMonitor monitor{SvioHealthSettings{}};
  WindowSignals s;
  s.frame.tracked_landmarks = 0;
  for (int i = 0; i < 100; ++i) EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDegraded);
  s = healthy_keyframe();
  s.frame.camera_frozen = true;
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDegraded);
  EXPECT_NE(monitor.judge(s).reason.find("frozen"), std::string::npos);
}

TEST(SvioHealthMonitor, VelocityInnovationAndBiasJumps) {
  SvioHealthMonitor monitor{SvioHealthSettings{}};
  WindowSignals s = healthy_keyframe();
  s.frame.velocity_innovation_mps = 0.5;  // 10 sigma
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDiverged);
  s = healthy_keyframe();
  s.solve->accel_bias_step = 5.0;
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDegraded);
  s.solve->accel_bias_step = 20.0;
  EXPECT_EQ(monitor.judge(s).health, SvioHealth::kDiverged);
  // Off: always ok.
  SvioHealthSettings off;
  off.enabled = false;
  EXPECT_EQ(SvioHealthMonitor(off).judge(s).health, SvioHealth::kOk);
}

TEST(SvioHealthSettings, ReadsItsSectionAndNamesABadKey) {
  const SvioHealthSettings s = read_svio_health_settings(
      ConfigNode::parse("{min_near_landmarks: 4, max_outlier_fraction: 0.6}", "health.yaml"));
  EXPECT_EQ(s.min_near_landmarks, 4);
  EXPECT_DOUBLE_EQ(s.max_outlier_fraction, 0.6);
  // Every key it documents is accepted.
  const SvioHealthSettings all = read_svio_health_settings(ConfigNode::parse(
      "{enabled: true, min_tracked_landmarks: 15, near_depth_m: 15, min_near_landmarks: 8, "
      "lost_tracked_landmarks: 5, max_outlier_fraction: 0.5, degraded_outlier_fraction: 0.25, "
      "min_checked_observations: 30, max_velocity_innovation_sigma: 6, degraded_bias_step: 3, "
      "max_bias_step: 10, max_propagation_s: 5, restart_grace_keyframes: 7, "
      "keyframes_off_to_diverge: 3}",
      "health.yaml"));
  EXPECT_EQ(all.restart_grace_keyframes, 7);
  EXPECT_EQ(all.keyframes_off_to_diverge, 3);
  const std::string unknown = test::error_of(
      [] { read_svio_health_settings(ConfigNode::parse("{near_depth: 4}", "health.yaml")); });
  EXPECT_NE(unknown.find("near_depth"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("health.yaml"), std::string::npos) << unknown;
  const std::string order = test::error_of([] {
    read_svio_health_settings(ConfigNode::parse(
        "{max_outlier_fraction: 0.2, degraded_outlier_fraction: 0.3}", "health.yaml"));
  });
  EXPECT_NE(order.find("degraded_outlier_fraction"), std::string::npos) << order;
  const std::string range = test::error_of(
      [] { read_svio_health_settings(ConfigNode::parse("{near_depth_m: -1}", "health.yaml")); });
  EXPECT_NE(range.find("near_depth_m"), std::string::npos) << range;
}

}  // namespace
}  // namespace fmc
