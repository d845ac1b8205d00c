// The sliding-window backend on the simulator's zigzag path with exact
// features: landmarks scattered about the path, projected through the true
// camera poses into a forward-looking stereo rig, and the simulated IMU.
// Without noise the window must follow the truth closely (the only errors are
// midpoint integration and first-order bias correction); with the D455's
// noise its drift must stay at odometry level; and every part of the window
// (marginalisation, gauge hold, re-anchoring) is exercised by the long run.
#include "graph/svio/sliding_window_estimator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <optional>
#include <random>
#include <utility>

#include "core/camera_model.hpp"
#include "core/so3.hpp"
#include "factors/anchored_bundle_tag_factor.hpp"
#include "sim/flight_path.hpp"
#include "sim/imu_simulator.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

struct Scene {
  FlightPath path;
  SimulatedImu imu;
  std::vector<Eigen::Vector3d> landmarks;
  StereoRig rig;
  bool noise = false;
  double max_visible_m = 40.0;  // points further away are not observed
  // Every n-th landmark (0: none) is a track that jumps between two corners
  // (as KLT does at an occluding contour): no right match, and in every other
  // keyframe interval (30 IMU samples, 0.15 s) the left observation is the next
  // landmark's.
  std::size_t jumping_every = 0;
  // Every n-th landmark (0: none) lies on a straight 3D edge that KLT slides
  // along: each view sees the point moved along the edge by up to
  // edge_slide_m (so along the edge's image), its position across the edge
  // exact. With edge_shapes the observations carry the tracker's noise shape
  // (full weight across, sqrt(1e-4 / 0.05) along: a perfect edge).
  std::size_t edge_every = 0;
  // Every n-th landmark (0: none) has no right view (its stereo match failed).
  std::size_t mono_every = 0;
  double edge_slide_m = 0.05;
  bool edge_shapes = false;
};

// The IMU is the body here (x forward, y left, z up); the cameras look along x.
StereoRig forward_stereo_rig() {
  Eigen::Matrix3d R_cam_imu;
  R_cam_imu << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  StereoRig rig;
  rig.T_left_imu = Pose(Eigen::Vector3d(0.02, 0.0, -0.01), Eigen::Quaterniond(R_cam_imu));
  rig.T_right_imu =
      Pose(Eigen::Vector3d(-0.095, 0.0, 0.0), Eigen::Quaterniond::Identity()) * rig.T_left_imu;
  rig.left_focal_px = rig.right_focal_px = 430.0;
  return rig;
}

Scene make_scene(bool noise) {
  FlightPattern pattern;
  pattern.longitudinal_m = 16.0;
  pattern.return_home = false;
  Scene scene{FlightPath(flight_segments(pattern), Pose(), FlightDynamics{}), {}, {}, {}, noise};
  ImuSimulationConfig config;
  config.noise = paper_imu_noise();
  config.add_noise = noise;
  config.initial_gyro_bias = Eigen::Vector3d(0.002, -0.001, 0.0015);
  config.initial_accel_bias = Eigen::Vector3d(0.02, -0.03, 0.01);
  scene.imu = simulate_imu(scene.path, config);
  scene.noise = noise;
  // Points on the ground, the deck (9 m up), the side walls and a far wall.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> along(-10.0, 45.0), across(-12.0, 12.0), up(0.0, 9.0);
  for (int i = 0; i < 6000; ++i) {
    const double x = along(rng), y = across(rng), z = up(rng);
    switch (i % 4) {
      case 0:
        scene.landmarks.emplace_back(x, y, 0.0);
        break;
      case 1:
        scene.landmarks.emplace_back(x, y, 9.0);
        break;
      case 2:
        scene.landmarks.emplace_back(x, y < 0 ? -12.0 : 12.0, z);
        break;
      default:
        scene.landmarks.emplace_back(45.0, y, z);
        break;
    }
  }
  scene.rig = forward_stereo_rig();
  return scene;
}

// Features of the frame at IMU sample `k`, ids = landmark indices.
FrameFeatures observe(const Scene& scene, std::size_t k, double pixel_sigma, std::mt19937* rng) {
  FrameFeatures frame;
  frame.t = scene.imu.samples[k].t;
  const Pose T_world_imu = scene.path.state(ns_to_seconds(frame.t)).T_world_body;
  std::normal_distribution<double> noise(0.0, pixel_sigma / 430.0);
  for (std::size_t i = 0; i < scene.landmarks.size() && frame.features.size() < 200; ++i) {
    const Eigen::Vector3d p_imu = T_world_imu.inverse() * scene.landmarks[i];
    TrackedFeature f;
    f.id = static_cast<long>(i);
    const bool on_edge = scene.edge_every > 0 && i % scene.edge_every == 0;
    // The edge's direction, fixed per landmark, and this view's slide along it.
    const Eigen::Vector3d edge_world =
        Eigen::Vector3d(std::cos(0.7 * i), std::sin(0.7 * i), 0.5 * std::cos(1.3 * i)).normalized();
    const double slide_m = scene.edge_slide_m * std::sin(4.0 * ns_to_seconds(frame.t) + i);
    for (const bool right : {false, true}) {
      const Pose T_cam_imu = right ? scene.rig.T_right_imu : scene.rig.T_left_imu;
      const Eigen::Vector3d p =
          T_cam_imu *
          (on_edge ? T_world_imu.inverse() * (scene.landmarks[i] + slide_m * edge_world) : p_imu);
      if (p.z() < 1.0 || p.z() > scene.max_visible_m) continue;
      const Eigen::Vector2d z = p.head<2>() / p.z();
      if (std::abs(z.x()) > 0.9 || std::abs(z.y()) > 0.55) continue;
      if (on_edge && scene.edge_shapes) {
        const Eigen::Vector3d q =
            p + 1e-3 * (T_cam_imu.q * (T_world_imu.q.conjugate() * edge_world));
        const Eigen::Vector2d along = (q.head<2>() / q.z() - z).normalized();
        Eigen::Matrix2d shape;
        shape.row(0) = Eigen::Vector2d(-along.y(), along.x()).transpose();
        shape.row(1) = std::sqrt(1e-4 / 0.05) * along.transpose();
        (right ? f.right_noise_shape : f.left_noise_shape) = shape;
      }
      const Eigen::Vector2d noisy =
          pixel_sigma > 0 ? Eigen::Vector2d(z.x() + noise(*rng), z.y() + noise(*rng)) : z;
      (right ? f.right_normalized : f.left_normalized) = noisy;
    }
    if (scene.mono_every > 0 && i % scene.mono_every == 0) f.right_normalized.reset();
    if (scene.jumping_every > 0 && i % scene.jumping_every == 0) {
      f.right_normalized.reset();
      if ((k / 30) % 2 == 1 && i + 1 < scene.landmarks.size()) {
        const Eigen::Vector3d p =
            scene.rig.T_left_imu * (T_world_imu.inverse() * scene.landmarks[i + 1]);
        f.left_normalized.reset();
        if (p.z() > 1.0) f.left_normalized = Eigen::Vector2d(p.head<2>() / p.z());
      }
    }
    if (f.left_normalized) frame.features.push_back(f);
  }
  return frame;
}

// Sensor faults injected into a run (flight times in s; a window [from, to)).
struct Faults {
  // The camera freezes: every frame repeats the features of the first frozen one.
  double frozen_from_s = 0.0, frozen_to_s = 0.0;
  // The accelerometer reads `spike` more (m/s^2, body frame).
  double spike_from_s = 0.0, spike_to_s = 0.0;
  Eigen::Vector3d spike = Eigen::Vector3d::Zero();
  // Every track is lost: no features, and afterwards every feature is new (new ids).
  double lost_from_s = 0.0, lost_to_s = 0.0;
  // No IMU sample (and so no frame: SVIO completes a frame when the IMU
  // reaches it); the first frame after restarts the window as SvioOdometry does.
  double imu_gap_from_s = 0.0, imu_gap_to_s = 0.0;
};

struct FrameHealth {
  double t_s = 0.0;
  SvioHealth health = SvioHealth::kOk;
  double position_error_m = 0.0;
  bool restart = false;
  std::string reason;
  WindowSignals signals;
};

struct RunResult {
  double max_position_error = 0.0, final_position_error = 0.0, max_rotation_error = 0.0;
  // The last frame's height above the truth's and its horizontal error.
  double final_height_offset = 0.0, final_horizontal_error = 0.0;
  std::vector<FrameHealth> frames_health;
  // The largest position error from `t_s` on, and the frames of each health from and to.
  double max_error_from(double t_s) const {
    double e = 0.0;
    for (const FrameHealth& f : frames_health)
      if (f.t_s >= t_s) e = std::max(e, f.position_error_m);
    return e;
  }
  int count(SvioHealth h, double from_s = 0.0, double to_s = 1e9) const {
    return static_cast<int>(std::count_if(
        frames_health.begin(), frames_health.end(),
        [&](const FrameHealth& f) { return f.health == h && f.t_s >= from_s && f.t_s < to_s; }));
  }
  double path_length = 0.0;
  double keyframe_time_s = 0.0, frame_time_s = 0.0;
  int keyframes = 0, frames = 0;
  SlidingWindowStatistics statistics;
  std::vector<WindowLandmark> landmarks;  // the window's at the end
};

// Runs the window from the truth at 3 s (still) to `end_s`, frames at 40 Hz
// (every fifth IMU sample), a keyframe every sixth frame.
RunResult run(const Scene& scene, SlidingWindowSettings settings, double pixel_sigma, double end_s,
              double blackout_from_s = 0.0, double blackout_to_s = 0.0, double kick_at_s = -1.0,
              const Faults& faults = {}, const Registries* with_registries = nullptr,
              const std::function<void(SlidingWindowEstimator&, TimeNs)>& before_frame = {}) {
  const auto own_registries = make_registries();
  const Registries* registries = with_registries ? with_registries : own_registries.get();
  const ImuNoiseParameters est_noise = imu_noise_from_kalibr(paper_imu_noise());
  // Solves end by their iteration bound, not the clock: the same result on a
  // loaded machine and under the sanitizers (5-10x slower), where 50 ms cut
  // them short (CI 2026-12-22: 7.0 mm against 1.3 mm).
  settings.max_solver_time_s = 60.0;
  SlidingWindowEstimator window(settings, *registries, scene.rig, est_noise);
  std::mt19937 rng(3);
  const std::size_t first = 600, step = 5;
  const KinematicState s0 = scene.path.state(ns_to_seconds(scene.imu.samples[first].t));
  NavigationState start;
  start.t = scene.imu.samples[first].t;
  start.T_IR_imu = s0.T_world_body;
  // The simulator adds its biases only with noise.
  if (scene.noise) {
    start.gyro_bias = scene.imu.biases[first].gyro_bias;
    start.accel_bias = scene.imu.biases[first].accel_bias;
  }
  window.start(start, observe(scene, first, pixel_sigma, &rng));
  ImuPreintegrator pre(est_noise, start.accel_bias, start.gyro_bias);
  pre.add(scene.imu.samples[first]);
  RunResult result;
  Eigen::Vector3d previous = s0.T_world_body.p;
  std::optional<std::vector<TrackedFeature>> frozen;
  bool gap_restarted = false;
  for (std::size_t k = first + 1, n = 1; ns_to_seconds(scene.imu.samples[k].t) < end_s; ++k) {
    ImuSample sample = scene.imu.samples[k];
    // A glitch: one sample with a 200 g spike (a knock, a corrupt reading).
    if (kick_at_s > 0.0 && std::abs(ns_to_seconds(sample.t) - kick_at_s) < 0.0025)
      sample.accel.x() += 2000.0;
    const double sample_s = ns_to_seconds(sample.t);
    if (sample_s >= faults.spike_from_s && sample_s < faults.spike_to_s)
      sample.accel += faults.spike;
    const bool in_gap = sample_s >= faults.imu_gap_from_s && sample_s < faults.imu_gap_to_s;
    if (in_gap) continue;
    pre.add(sample);
    if ((k - first) % step != 0) continue;
    FrameFeatures frame = observe(scene, k, pixel_sigma, &rng);
    const double t_s = ns_to_seconds(frame.t);
    if (t_s >= blackout_from_s && t_s < blackout_to_s) frame.features.clear();
    if (t_s >= faults.frozen_from_s && t_s < faults.frozen_to_s) {
      if (!frozen) frozen = frame.features;
      frame.features = *frozen;
    }
    if (t_s >= faults.lost_from_s && t_s < faults.lost_to_s) frame.features.clear();
    if (faults.lost_to_s > 0.0 && t_s >= faults.lost_to_s)
      for (TrackedFeature& f : frame.features) f.id += 1000000;
    frame.keyframe = n++ % 6 == 0;
    const bool after_gap = faults.imu_gap_to_s > 0.0 && t_s >= faults.imu_gap_to_s &&
                           !std::exchange(gap_restarted, true);
    if (before_frame) before_frame(window, frame.t);
    const WindowFrameEstimate e =
        after_gap ? window.restart_after_imu_gap(frame, faults.imu_gap_to_s - faults.imu_gap_from_s)
                  : window.add_frame(frame, pre);
    (e.keyframe ? result.keyframe_time_s : result.frame_time_s) += e.solve_time_s;
    (e.keyframe ? result.keyframes : result.frames) += 1;
    const KinematicState truth = scene.path.state(ns_to_seconds(frame.t));
    const double error = (e.state.T_IR_imu.p - truth.T_world_body.p).norm();
    result.max_position_error = std::max(result.max_position_error, error);
    result.final_position_error = error;
    result.final_height_offset = e.state.T_IR_imu.p.z() - truth.T_world_body.p.z();
    result.final_horizontal_error = (e.state.T_IR_imu.p - truth.T_world_body.p).head<2>().norm();
    result.frames_health.push_back(
        {t_s, e.verdict.health, error, e.reinitialized, e.verdict.reason, e.signals});
    result.max_rotation_error =
        std::max(result.max_rotation_error,
                 log_so3(truth.T_world_body.q.conjugate() * e.state.T_IR_imu.q).norm());
    result.path_length += (truth.T_world_body.p - previous).norm();
    previous = truth.T_world_body.p;
    EXPECT_TRUE(e.state.T_IR_imu.p.allFinite());
    if (e.keyframe) {
      const NavigationState& kf = window.last_keyframe_state();
      pre = ImuPreintegrator(est_noise, kf.accel_bias, kf.gyro_bias);
      pre.add(scene.imu.samples[k]);
    }
  }
  result.statistics = window.statistics();
  result.landmarks = window.window_landmarks();
  return result;
}

// 22 s of flight from the take-off at 3 s: climb, two zigzag legs.
constexpr double kEndS = 25.0;

TEST(SlidingWindowEstimator, FollowsTheTruthWithExactMeasurements) {
  const Scene scene = make_scene(false);
  const RunResult r = run(scene, SlidingWindowSettings{}, 0.0, kEndS);
  std::printf(
      "exact: path %.1f m, max error %.4f m, final %.4f m, max rotation %.4f deg, "
      "%ld marginalisations, %ld reinitialisations\n",
      r.path_length, r.max_position_error, r.final_position_error,
      r.max_rotation_error * 180.0 / M_PI, r.statistics.marginalizations,
      r.statistics.reinitializations);
  std::printf("backend: %.2f ms per keyframe (%d), %.2f ms per other frame (%d)\n",
              1e3 * r.keyframe_time_s / r.keyframes, r.keyframes, 1e3 * r.frame_time_s / r.frames,
              r.frames);
  std::printf(
      "  window solves %.1f s (%.1f iterations each), marginalisation %.1f s, tracking %.1f s\n",
      r.statistics.window_solve_s,
      double(r.statistics.solver_iterations) / r.statistics.window_solves,
      r.statistics.marginalization_s, r.statistics.tracking_s);
  EXPECT_GT(r.path_length, 12.0);
  EXPECT_GT(r.statistics.marginalizations, 100);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  // Exact data: what is left are midpoint-integration errors, far below a mm
  // (measured < 0.1 mm); 5 mm and 0.05 degrees leave room for the solver's
  // tolerances.
  EXPECT_LT(r.max_position_error, 0.005);
  EXPECT_LT(r.max_rotation_error, 0.05 * M_PI / 180.0);
}

// The landmark log's account of the window: with exact data every landmark
// is where the scene put it (IR is the world here), at its depth along the
// anchor's axis, and reprojects to its views within the solver's tolerance.
TEST(SlidingWindowEstimator, ReportsItsLandmarks) {
  const Scene scene = make_scene(false);
  const RunResult r = run(scene, SlidingWindowSettings{}, 0.0, 8.0);
  ASSERT_GT(r.landmarks.size(), 50u);
  int seen_again = 0;
  for (const WindowLandmark& l : r.landmarks) {
    const Eigen::Vector3d truth = scene.landmarks[static_cast<std::size_t>(l.id)];
    EXPECT_LT((l.p_IR - truth).norm(), 0.01 + 1e-3 * l.depth_m) << "landmark " << l.id;
    const KinematicState anchor = scene.path.state(ns_to_seconds(l.anchor_t));
    const Eigen::Vector3d p_left = scene.rig.T_left_imu * (anchor.T_world_body.inverse() * truth);
    EXPECT_NEAR(l.depth_m, p_left.z(), 0.01 + 1e-3 * p_left.z()) << "landmark " << l.id;
    EXPECT_LT((l.bearing - p_left.head<2>() / p_left.z()).norm(), 1e-6);
    EXPECT_LT(l.rms_px, 0.05) << "landmark " << l.id;
    seen_again += l.other_frames > 0;
    EXPECT_GE(l.right_views, 1) << "exact stereo: every landmark has its right view";
  }
  EXPECT_GT(seen_again, static_cast<int>(r.landmarks.size()) / 2);
}

// The far wall moved to 400 m, beyond the stereo baseline's reach (0.1 px of
// disparity): with far points on, its landmarks start at the far limit and
// stay; exact data must still give the exact-data accuracy.
TEST(SlidingWindowEstimator, FarPointsBeyondTheBaselineAreKeptAndHarmless) {
  Scene scene = make_scene(false);
  for (Eigen::Vector3d& p : scene.landmarks)
    if (p.x() == 45.0) p.x() = 400.0;
  scene.max_visible_m = 1000.0;
  SlidingWindowSettings settings;
  settings.far_point_disparity_px = 2.0;
  const RunResult r = run(scene, settings, 0.0, kEndS);
  std::printf("far points: %ld started at the far limit, max error %.4f m, %.4f deg\n",
              r.statistics.far_landmarks, r.max_position_error,
              r.max_rotation_error * 180.0 / M_PI);
  EXPECT_GT(r.statistics.far_landmarks, 20);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  EXPECT_LT(r.max_position_error, 0.005);
  EXPECT_LT(r.max_rotation_error, 0.05 * M_PI / 180.0);
  // Off (the default), none is made.
  EXPECT_EQ(run(scene, SlidingWindowSettings{}, 0.0, 6.0).statistics.far_landmarks, 0);
}

TEST(SlidingWindowEstimator, DriftsLittleWithSensorNoise) {
  const Scene scene = make_scene(true);
  const RunResult r = run(scene, SlidingWindowSettings{}, 0.5, kEndS);
  std::printf(
      "noisy: path %.1f m, max error %.3f m, final %.3f m (%.2f %%), max rotation %.3f deg\n",
      r.path_length, r.max_position_error, r.final_position_error,
      100.0 * r.final_position_error / r.path_length, r.max_rotation_error * 180.0 / M_PI);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  EXPECT_LT(r.final_position_error, 0.01 * r.path_length);
  EXPECT_LT(r.max_rotation_error, 1.0 * M_PI / 180.0);
}

// Tracks that jump between two corners have no stereo depth and a two-view
// depth their other views contradict: validated, they never enter the window,
// and exact data keeps the exact-data accuracy; unvalidated, each enters the
// solve with residuals of many pixels until the outlier test removes it.
TEST(SlidingWindowEstimator, NewLandmarksTheirOtherViewsContradictWait) {
  Scene scene = make_scene(false);
  scene.jumping_every = 10;
  const RunResult validated = run(scene, SlidingWindowSettings{}, 0.0, 12.0);
  SlidingWindowSettings off;
  off.validate_new_landmarks = false;
  const RunResult unvalidated = run(scene, off, 0.0, 12.0);
  std::printf(
      "jumping tracks: validated %ld refused, max error %.4f m %.4f deg; unvalidated %.4f m "
      "%.4f deg\n",
      validated.statistics.initializations_refused, validated.max_position_error,
      validated.max_rotation_error * 180.0 / M_PI, unvalidated.max_position_error,
      unvalidated.max_rotation_error * 180.0 / M_PI);
  EXPECT_GT(validated.statistics.initializations_refused, 50);
  EXPECT_EQ(unvalidated.statistics.initializations_refused, 0);
  EXPECT_EQ(validated.statistics.reinitializations, 0);
  EXPECT_LT(validated.max_position_error, 0.005);
  EXPECT_LT(validated.max_rotation_error, 0.05 * M_PI / 180.0);
  EXPECT_GT(unvalidated.max_position_error, 2.0 * validated.max_position_error);
}

// A third of the landmarks without a right view: with two-view landmarks on
// (the default) they start once the window has moved far enough and carry
// their exact depth; off (or with a baseline floor the flight never reaches),
// none of them enters the window, and the stereo landmarks alone keep the
// exact-data accuracy.
TEST(SlidingWindowEstimator, TwoViewLandmarksCanBeSwitchedOff) {
  Scene scene = make_scene(false);
  scene.mono_every = 3;
  const RunResult on = run(scene, SlidingWindowSettings{}, 0.0, 10.0);
  SlidingWindowSettings settings;
  settings.two_view_landmarks = false;
  const RunResult off = run(scene, settings, 0.0, 10.0);
  const auto without_right = [](const RunResult& r) {
    return std::count_if(r.landmarks.begin(), r.landmarks.end(),
                         [](const WindowLandmark& l) { return l.right_views == 0; });
  };
  std::printf("no right view: %ld landmarks in the window with two views on, %ld off\n",
              static_cast<long>(without_right(on)), static_cast<long>(without_right(off)));
  // A baseline floor longer than the flight has the same effect; one of
  // 0.3 m (the window moves ~0.5 m/s) leaves some of them.
  settings = SlidingWindowSettings{};
  settings.two_view_min_baseline_m = 1e3;
  const RunResult unreachable = run(scene, settings, 0.0, 10.0);
  settings.two_view_min_baseline_m = 0.3;
  const RunResult floor = run(scene, settings, 0.0, 10.0);
  std::printf("  with a baseline floor of 1 km %ld, of 0.3 m %ld\n",
              static_cast<long>(without_right(unreachable)),
              static_cast<long>(without_right(floor)));
  EXPECT_GT(without_right(on), 10);
  EXPECT_EQ(without_right(off), 0);
  EXPECT_EQ(without_right(unreachable), 0);
  EXPECT_GT(without_right(floor), 0);
  for (const RunResult* r : {&on, &off, &floor}) {
    EXPECT_EQ(r->statistics.reinitializations, 0);
    EXPECT_LT(r->max_position_error, 0.005);
    EXPECT_LT(r->max_rotation_error, 0.05 * M_PI / 180.0);
  }
}

// A fifth of the landmarks on straight edges whose tracks slide along them by
// up to 5 cm (2-4 px at 5-10 m): with isotropic pixel noise the slides under
// the 3 px outlier gate pull the window; with the tracker's noise shapes only
// the across-edge component counts in the solve, which is exact, and the
// window keeps the exact-data accuracy, whether the gates measure plain pixels
// (the default: the larger slides are dropped) or the shaped error (they stay).
TEST(SlidingWindowEstimator, EdgeNoiseShapesIgnoreTheSlideAlongAnEdge) {
  Scene scene = make_scene(false);
  scene.edge_every = 5;
  const RunResult isotropic = run(scene, SlidingWindowSettings{}, 0.0, 8.0);
  scene.edge_shapes = true;
  const RunResult shaped = run(scene, SlidingWindowSettings{}, 0.0, 8.0);
  SlidingWindowSettings shaped_gates;
  shaped_gates.edge_noise_in_outlier_gate = true;
  const RunResult kept = run(scene, shaped_gates, 0.0, 8.0);
  std::printf(
      "edge slides: isotropic max error %.4f m %.4f deg; shaped %.4f m %.4f deg (%ld outliers), "
      "shaped gates %.4f m %.4f deg (%ld outliers)\n",
      isotropic.max_position_error, isotropic.max_rotation_error * 180.0 / M_PI,
      shaped.max_position_error, shaped.max_rotation_error * 180.0 / M_PI,
      shaped.statistics.outliers_removed, kept.max_position_error,
      kept.max_rotation_error * 180.0 / M_PI, kept.statistics.outliers_removed);
  EXPECT_EQ(shaped.statistics.reinitializations, 0);
  EXPECT_EQ(kept.statistics.reinitializations, 0);
  // Measured 0.1 mm and 1.3 mm against 20 mm: the exact-data bound of the
  // tests above, and a fifth of the isotropic error at most.
  EXPECT_LT(shaped.max_position_error, 0.005);
  EXPECT_LT(kept.max_position_error, 0.005);
  EXPECT_GT(isotropic.max_position_error,
            5.0 * std::max(shaped.max_position_error, kept.max_position_error));
  EXPECT_LT(kept.statistics.outliers_removed, shaped.statistics.outliers_removed);
}

// Half a second without a single feature (a dark patch, motion blur): the IMU
// carries the state through and the window picks up again.
TEST(SlidingWindowEstimator, SurvivesFramesWithoutFeatures) {
  const Scene scene = make_scene(true);
  const RunResult r = run(scene, SlidingWindowSettings{}, 0.5, 15.0, 10.0, 10.5);
  std::printf("blackout: max error %.3f m, final %.3f m\n", r.max_position_error,
              r.final_position_error);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  // 0.5 s of IMU only: ~0.5 * 0.05 m/s^2 * 0.25 s^2 of bias-driven drift, cm.
  EXPECT_LT(r.max_position_error, 0.1);
}

// An IMU glitch that throws the state far off (implausible speed) is caught:
// the window restarts from the last good state, carried forward, and goes on
// without a NaN and without losing the frame.
TEST(SlidingWindowEstimator, RestartsAfterADivergence) {
  const Scene scene = make_scene(true);
  SlidingWindowSettings settings;
  settings.max_speed_mps = 3.0;  // the flight's peak is 1.75 m/s
  const RunResult r = run(scene, settings, 0.5, 15.0, 0.0, 0.0, 10.0);
  std::printf("glitch: %ld restarts, max error %.3f m, final %.3f m\n",
              r.statistics.reinitializations, r.max_position_error, r.final_position_error);
  EXPECT_GE(r.statistics.reinitializations, 1);
  EXPECT_LE(r.statistics.reinitializations, 3);
  // The restart loses the window's knowledge but not the frame: decimetres.
  EXPECT_LT(r.final_position_error, 0.5);
}

// The health monitor (graph/svio/svio_health.hpp) on the noisy flight, without
// faults: never diverged, and ok nearly throughout (the scene keeps 100+
// landmarks in view, most within 15 m).
TEST(SvioHealth, ACleanFlightIsNeverFlaggedDiverged) {
  const Scene scene = make_scene(true);
  const RunResult r = run(scene, SlidingWindowSettings{}, 0.5, kEndS);
  const int frames = static_cast<int>(r.frames_health.size());
  std::printf("clean: %d frames, %d ok, %d degraded, %d diverged\n", frames,
              r.count(SvioHealth::kOk), r.count(SvioHealth::kDegraded),
              r.count(SvioHealth::kDiverged));
  EXPECT_EQ(r.count(SvioHealth::kDiverged), 0);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  EXPECT_GT(r.count(SvioHealth::kOk), frames * 95 / 100);
}

// Injected faults: each is flagged while it lasts (or within half a second),
// the window is ok again for nine in ten frames from a second after it on,
// and the error from the fault on stays under a bound from the math below.
// FMC_DEBUG_HEALTH=1 prints every frame around the fault.
struct FaultCase {
  const char* name;
  Faults faults;
  double from_s, to_s;  // the fault
};

// Returns the run, for checks of a case's own.
RunResult expect_flagged_and_recovered(const FaultCase& c, double max_error_m, bool restart) {
  const Scene scene = make_scene(true);
  const RunResult r = run(scene, SlidingWindowSettings{}, 0.5, 20.0, 0, 0, -1, c.faults);
  const int flagged = r.count(SvioHealth::kDegraded, c.from_s, c.to_s + 0.5) +
                      r.count(SvioHealth::kDiverged, c.from_s, c.to_s + 0.5);
  // Ok again within a second of the fault's end and from then on.
  const int after = r.count(SvioHealth::kOk, c.to_s + 1.0) +
                    r.count(SvioHealth::kDegraded, c.to_s + 1.0) +
                    r.count(SvioHealth::kDiverged, c.to_s + 1.0);
  const int ok_after = r.count(SvioHealth::kOk, c.to_s + 1.0);
  std::printf(
      "%s: %d frames flagged, %ld restarts, ok after it %d of %d, max error from it on "
      "%.3f m (bound %.3f m)\n",
      c.name, flagged, r.statistics.reinitializations, ok_after, after, r.max_error_from(c.from_s),
      max_error_m);
  if (std::getenv("FMC_DEBUG_HEALTH"))
    for (const FrameHealth& f : r.frames_health)
      if (f.t_s > c.from_s - 0.3 && f.t_s < c.to_s + 2.0)
        std::printf("  %.3f %s %.3f%s %s [tracked %d, window %d, near %d, frame off %d/%d]\n",
                    f.t_s, to_string(f.health).c_str(), f.position_error_m,
                    f.restart ? " restart" : "", f.reason.c_str(),
                    f.signals.frame.tracked_landmarks,
                    f.signals.solve ? f.signals.solve->window_landmarks : 0,
                    f.signals.solve ? f.signals.solve->near_landmarks : 0,
                    f.signals.frame.observations.rejected, f.signals.frame.observations.checked);
  EXPECT_GT(flagged, 0) << c.name;
  EXPECT_GT(ok_after, after * 9 / 10) << c.name;
  EXPECT_EQ(r.statistics.reinitializations > 0, restart) << c.name;
  EXPECT_LT(r.max_error_from(c.from_s), max_error_m) << c.name;
  return r;
}

// Bounds: with the IMU alone for T seconds the error grows by the velocity's
// spread (the start prior's 0.05 m/s) times T and half the accelerometer
// bias's spread (0.05 m/s^2) times T^2, twice that to leave room for the
// window's own error before the fault.
double imu_only_bound_m(double T) { return 2.0 * (0.05 * T + 0.5 * 0.05 * T * T); }

// The image repeats for 2 s (a stalled driver): no measurement, the IMU
// carries the window, no restart.
TEST(SvioHealth, AFrozenCameraIsFlaggedAndRecovered) {
  FaultCase c{"frozen camera 2 s", {}, 8.0, 10.0};
  c.faults.frozen_from_s = 8.0;
  c.faults.frozen_to_s = 10.0;
  expect_flagged_and_recovered(c, imu_only_bound_m(2.0), false);
}

// 5 g on the accelerometer for 1 s: vision contradicts it, each frame whose
// observations it pushes off restarts from the landmarks' pose. Until a
// frame is caught the spike moves the state by 0.5 * 49 m/s^2 * t^2: 1 m in
// 0.2 s (8 frames at 40 Hz), the bound.
TEST(SvioHealth, AnImuSpikeIsFlaggedAndRecovered) {
  FaultCase c{"IMU spike 5 g for 1 s", {}, 8.0, 9.0};
  c.faults.spike_from_s = 8.0;
  c.faults.spike_to_s = 9.0;
  c.faults.spike = Eigen::Vector3d(5.0 * 9.81, 0.0, 0.0);
  expect_flagged_and_recovered(c, 0.5 * 5.0 * 9.81 * 0.2 * 0.2, true);
}

// Every track lost for 1 s, all features new afterwards: the IMU carries the
// window and new landmarks start from stereo, no restart.
TEST(SvioHealth, EveryTrackLostIsFlaggedAndRecovered) {
  FaultCase c{"every track lost for 1 s", {}, 8.0, 9.0};
  c.faults.lost_from_s = 8.0;
  c.faults.lost_to_s = 9.0;
  expect_flagged_and_recovered(c, imu_only_bound_m(1.0), false);
}

// 3 s without a corner (a blank wall, the sky): as above, three times longer.
TEST(SvioHealth, ATexturelessStretchIsFlaggedAndRecovered) {
  FaultCase c{"textureless for 3 s", {}, 8.0, 11.0};
  c.faults.lost_from_s = 8.0;
  c.faults.lost_to_s = 11.0;
  expect_flagged_and_recovered(c, imu_only_bound_m(3.0), false);
}

// 1 s without the IMU (a USB reset): no preintegration spans it, so the first
// frame after restarts the window from the landmarks' pose (diverged, "IMU
// gap"); from there vision places every frame as before the fault. The
// velocity restarts at its pre-gap value under the restart's 1 m/s prior:
// until the window observes it again (a window's worth, 10 keyframes at
// 6.7 Hz, 1.5 s) a velocity error of at most the path's change over the gap
// (~0.5 m/s here) moves the pose by what vision lets through; bound: the IMU-only
// growth over the gap and that window, imu_only_bound_m(2.5).
TEST(SvioHealth, AnImuGapRestartsTheWindowFromVision) {
  FaultCase c{"IMU gap of 1 s", {}, 8.0, 9.0};
  c.faults.imu_gap_from_s = 8.0;
  c.faults.imu_gap_to_s = 9.0;
  const RunResult r = expect_flagged_and_recovered(c, imu_only_bound_m(2.5), true);
  const auto restart = std::find_if(r.frames_health.begin(), r.frames_health.end(),
                                    [](const FrameHealth& f) { return f.restart; });
  ASSERT_NE(restart, r.frames_health.end());
  EXPECT_GE(restart->t_s, 9.0);
  EXPECT_LT(restart->t_s, 9.05);
  EXPECT_EQ(restart->health, SvioHealth::kDiverged);
  EXPECT_NE(restart->reason.find("IMU gap of 1.00 s"), std::string::npos) << restart->reason;
}

// The window's factors are named in YAML; the role of each follows from its
// registered type's states, so a wrong type is an error naming the entry.
TEST(SlidingWindowEstimator, FactorsComeFromTheConfig) {
  auto registries = make_registries();
  const SlidingWindowSettings s = read_sliding_window_settings(
      ConfigNode::parse("{keyframes: 5, factors: [{type: imu_preintegration}, "
                        "{type: stereo_reprojection, camera: left, weight: 2.0}]}",
                        "window.yaml"),
      *registries);
  EXPECT_EQ(s.keyframes, 5);
  EXPECT_TRUE(s.imu.enabled);
  EXPECT_TRUE(s.left.enabled);
  EXPECT_DOUBLE_EQ(s.left.weight, 2.0);
  EXPECT_FALSE(s.right.enabled);
  EXPECT_FALSE(s.depth.enabled);
  EXPECT_FALSE(s.prior.enabled);
  const auto error_of = [&](const std::string& yaml) {
    return test::error_of(
        [&] { read_sliding_window_settings(ConfigNode::parse(yaml, "window.yaml"), *registries); });
  };
  EXPECT_NE(error_of("{factors: [{type: stereo_reprojecton, camera: left}]}")
                .find("did you mean 'stereo_reprojection'"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: relative_pose}]}").find("does not tie the states"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: stereo_reprojection, camera: middle}]}")
                .find("expected left or right"),
            std::string::npos);
  EXPECT_NE(error_of("{keyframes: 1}").find("keyframes"), std::string::npos);
  EXPECT_NE(error_of("{keyframe: 10}").find("did you mean 'keyframes'"), std::string::npos);
  // Values that would leave the window unsolved or without vision.
  for (const char* bound : {"0", "-1"})
    EXPECT_EQ(error_of(std::string("{max_solver_time_s: ") + bound + "}"),
              "window.yaml:1: max_solver_time_s: must be positive (seconds; 0 never solves the "
              "window)");
  EXPECT_EQ(error_of("{pixel_sigma: 1e308}"),
            "window.yaml:1: pixel_sigma: must be in (0, 100] (pixels)");
  // The tag gate (tags inside the window).
  EXPECT_EQ(error_of("{tag_gate: {quantile: 2}}"),
            "window.yaml:1: tag_gate.quantile: must be in (0.5, 1)");
  EXPECT_NE(error_of("{tag_gate: {min_drift: 1}}").find("did you mean 'min_drift_m'"),
            std::string::npos);
  EXPECT_DOUBLE_EQ(
      read_sliding_window_settings(
          ConfigNode::parse("{tag_gate: {drift_fraction: 0.05}}", "w.yaml"), *registries)
          .tag_gate.drift_fraction,
      0.05);
  // Weights as in fusion.factors, fixed ones only.
  const SlidingWindowSettings policy = read_sliding_window_settings(
      ConfigNode::parse("{factors: [{type: stereo_reprojection, camera: left, weight: {policy: "
                        "fixed, value: 0.5}}]}",
                        "window.yaml"),
      *registries);
  EXPECT_DOUBLE_EQ(policy.left.weight, 0.5);
  EXPECT_NE(error_of("{factors: [{type: imu_preintegration, weight: {policy: residual}}]}")
                .find("the window takes fixed weights"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: imu_preintegration, weight: 0}]}").find("must be positive"),
            std::string::npos);
  // A source is for factors on one keyframe's states; the window's own
  // factors take none, nor a camera where there is none.
  EXPECT_NE(
      error_of("{factors: [{type: imu_preintegration, source: baro}]}").find("'source' is for"),
      std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: stereo_reprojection, camera: left, source: x}]}")
                .find("'source' is for"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: absolute_pose, source: mocap, camera: left}]}")
                .find("camera: is for reprojection factors only"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: imu_preintegration, camera: left}]}")
                .find("camera: is for reprojection factors only"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: relative_pose, source: odom}]}")
                .find("must tie one keyframe's states"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: stereo_depth, sigma: 2}]}").find("pixel_sigma"),
            std::string::npos);
  // The marginalisation prior is a registered type of variable arity: its
  // group takes a weight and a loss, not a sigma or a source.
  const SlidingWindowSettings prior = read_sliding_window_settings(
      ConfigNode::parse("{factors: [{type: marginalization_prior, name: kept, weight: 2, "
                        "loss: {type: cauchy, scale: 3}}]}",
                        "window.yaml"),
      *registries);
  EXPECT_TRUE(prior.prior.enabled);
  EXPECT_EQ(prior.prior.type, "marginalization_prior");
  EXPECT_DOUBLE_EQ(prior.prior.weight, 2.0);
  EXPECT_NE(prior.prior.loss_yaml.find("cauchy"), std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: marginalization_prior, sigma: 1}]}")
                .find("factors[0].sigma: unknown key 'sigma'"),
            std::string::npos);
  EXPECT_NE(error_of("{factors: [{type: marginalization_prior, source: x}]}")
                .find("factors[0].source: unknown key 'source'"),
            std::string::npos);
}

// A measurement of the wrong size is an error naming its source and stamp;
// one of a source no factor takes is counted unused.
TEST(SlidingWindowEstimator, MeasurementsOfTheWrongSizeAreErrors) {
  auto registries = make_registries();
  const SlidingWindowSettings s = read_sliding_window_settings(
      ConfigNode::parse("{factors: [{type: absolute_pose, source: mocap, sigma: 0.01}]}",
                        "window.yaml"),
      *registries);
  SlidingWindowEstimator window(s, *registries, forward_stereo_rig(),
                                imu_noise_from_kalibr(paper_imu_noise()));
  EXPECT_EQ(test::error_of([&] {
              window.add_measurement("mocap", 2'000'000'000, {1.0, 2.0});
            }),
            "measurement 'mocap' at 2.000000000 s: has 2 values, factor 'absolute_pose' takes 7");
  window.add_measurement("baro", 2'000'000'000, {1.0});
  EXPECT_EQ(window.statistics().measurements_unused, 1);
}

// The marginalisation prior can be switched off (an ablation): the oldest
// keyframe then holds the gauge and the window still follows the truth.
TEST(SlidingWindowEstimator, RunsWithoutTheMarginalizationPrior) {
  const Scene scene = make_scene(false);
  SlidingWindowSettings settings;
  settings.prior.enabled = false;
  const RunResult r = run(scene, settings, 0.0, 12.0);
  EXPECT_EQ(r.statistics.marginalizations, 0);
  EXPECT_LT(r.max_position_error, 0.01);
}

// Ablations of the window by YAML alone: a factor left out of
// svio.window.factors is not in the window, and the window still follows the
// truth. Without the right camera's reprojections and the stereo depth the
// depths come from the left views across keyframes alone (the frontend's
// stereo match still starts them), which exact data determines as well.
TEST(SlidingWindowEstimator, FactorsLeftOutByYamlAloneLeaveTheWindow) {
  auto registries = make_registries();
  const Scene scene = make_scene(false);
  const auto settings_of = [&](const std::string& factors) {
    return read_sliding_window_settings(
        ConfigNode::parse("{factors: [" + factors + "]}", "window.yaml"), *registries);
  };
  const std::string imu = "{type: imu_preintegration}";
  const std::string left = "{type: stereo_reprojection, camera: left, loss: {type: huber}}";
  const std::string right = "{type: stereo_reprojection, camera: right, loss: {type: huber}}";
  const std::string depth = "{type: stereo_depth, loss: {type: huber}}";
  const std::string prior = "{type: marginalization_prior}";
  const SlidingWindowSettings full =
      settings_of(imu + ", " + left + ", " + right + ", " + depth + ", " + prior);
  const SlidingWindowSettings left_only = settings_of(imu + ", " + left + ", " + prior);
  const SlidingWindowSettings no_depth =
      settings_of(imu + ", " + left + ", " + right + ", " + prior);
  EXPECT_TRUE(full.right.enabled && full.depth.enabled);
  EXPECT_FALSE(left_only.right.enabled || left_only.depth.enabled);
  EXPECT_TRUE(no_depth.right.enabled);
  EXPECT_FALSE(no_depth.depth.enabled);
  constexpr double kEnd = 8.0;  // past the take-off, 10+ keyframes marginalised
  const RunResult with_all = run(scene, full, 0.5, kEnd);
  for (const SlidingWindowSettings* ablated : {&left_only, &no_depth}) {
    // Exact data: within the exact-data accuracy of the full window.
    const RunResult exact = run(scene, *ablated, 0.0, kEnd);
    EXPECT_EQ(exact.statistics.reinitializations, 0);
    EXPECT_LT(exact.max_position_error, 0.01);
    // With pixel noise the factors left out change the solution: they were
    // in the full window and are not in this one. The drift bound is twice
    // the full window's (DriftsLittleWithSensorNoise: 1 % of the path) for a
    // window with at most half its observations.
    const RunResult noisy = run(scene, *ablated, 0.5, kEnd);
    EXPECT_NE(noisy.final_position_error, with_all.final_position_error);
    EXPECT_LT(noisy.final_position_error, 0.02 * noisy.path_length);
  }
}

// The default window's factors and, after them, `extra` (", {...}" entries).
SlidingWindowSettings window_settings_with(const Registries& registries, const std::string& extra) {
  return read_sliding_window_settings(
      ConfigNode::parse("{factors: [{type: imu_preintegration}, "
                        "{type: stereo_reprojection, camera: left, loss: {type: huber}}, "
                        "{type: stereo_reprojection, camera: right, loss: {type: huber}}, "
                        "{type: stereo_depth, loss: {type: huber}}, "
                        "{type: marginalization_prior}" +
                            extra + "]}",
                        "window.yaml"),
      registries);
}

// A plugin factor in the window by YAML alone: the example altitude plugin
// (r = (p_z - z) / sigma on a keyframe's pose) fed by a barometer reading
// 0.3 m above the truth. With the start prior's position spread opened to
// 100 m, height is a gauge direction of visual-inertial odometry (nothing but
// the start prior sees it), so the barometer alone sets it: the window's
// height is the truth's plus 0.3 m, to the barometer's sigma over the
// readings (0.01 m / sqrt(N) ~ 1 mm) and the exact-data window's 5 mm, while
// the horizontal position stays the exact-data window's. Without the factor
// the same window keeps the start's height.
TEST(SlidingWindowEstimator, APluginFactorListedInTheWindowHoldsItsState) {
  auto registries = make_registries();
  registries->load_plugin(std::string(FMC_PLUGIN_DIR) + "/libfmc_altitude_factor.so");
  const auto settings_of = [&](const std::string& extra) {
    SlidingWindowSettings s = window_settings_with(*registries, extra);
    s.start_prior.position_m = 100.0;
    return s;
  };
  const SlidingWindowSettings with_baro =
      settings_of(", {type: altitude, source: baro, sigma: 0.01}");
  ASSERT_EQ(with_baro.measurement_factors.size(), 1u);
  EXPECT_EQ(with_baro.measurement_factors[0].source, "baro");
  const Scene scene = make_scene(false);
  constexpr double kOffsetM = 0.3, kEnd = 8.0;  // past the take-off, 10+ marginalisations
  const auto feed = [&](SlidingWindowEstimator& window, TimeNs t) {
    const double z = scene.path.state(ns_to_seconds(t)).T_world_body.p.z();
    window.add_measurement("baro", t, {z + kOffsetM});
  };
  const RunResult r = run(scene, with_baro, 0.0, kEnd, 0.0, 0.0, -1.0, {}, registries.get(), feed);
  EXPECT_GT(r.statistics.measurements_attached, 20);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  const RunResult plain =
      run(scene, settings_of(""), 0.0, kEnd, 0.0, 0.0, -1.0, {}, registries.get(), feed);
  EXPECT_EQ(plain.statistics.measurements_attached, 0);
  EXPECT_NEAR(plain.final_height_offset, 0.0, 0.005) << "without the factor: the start's height";
  EXPECT_NEAR(r.final_height_offset, kOffsetM, 0.006) << "with it: the barometer's height";
  EXPECT_LT(r.final_horizontal_error, 0.005);
  std::printf("height above the truth: %.4f m with the barometer, %.4f m without\n",
              r.final_height_offset, plain.final_height_offset);

  // A plugin state in the window: baro_altitude ties a keyframe's pose and
  // the barometer's zero (altitude_offset, one state of the window, kept
  // across marginalisations). With the start's height held (the default
  // start prior, 1 mm), z + offset = reading gives the zero (5 m here) and
  // leaves the height where vision and the IMU put it.
  SlidingWindowSettings with_zero =
      settings_of(", {type: baro_altitude, source: baro, sigma: 0.01}");
  with_zero.start_prior = StartPriorSettings{};
  constexpr double kZeroM = 5.0;
  double zero_estimate = 0.0;
  const auto feed_zero = [&](SlidingWindowEstimator& window, TimeNs t) {
    if (const std::vector<double>* zero = window.window_state("altitude_offset"))
      zero_estimate = (*zero)[0];
    const double z = scene.path.state(ns_to_seconds(t)).T_world_body.p.z();
    window.add_measurement("baro", t, {z + kZeroM});
  };
  const RunResult zero =
      run(scene, with_zero, 0.0, kEnd, 0.0, 0.0, -1.0, {}, registries.get(), feed_zero);
  EXPECT_GT(zero.statistics.measurements_attached, 20);
  EXPECT_EQ(zero.statistics.reinitializations, 0);
  EXPECT_NEAR(zero_estimate, kZeroM, 0.01) << "the window's estimate of the barometer's zero";
  EXPECT_NEAR(zero.final_height_offset, 0.0, 0.006) << "the height is not pulled to the reading";
  std::printf("barometer zero %.4f m (true %.1f), height above the truth %.4f m\n", zero_estimate,
              kZeroM, zero.final_height_offset);
}

// Corners of mapped points for tags inside the window: before each frame, the
// first 16 of a fixed subset of the scene's points within 15 m in view of the
// left camera, exact, mapped in a world frame W = T_W_IR IR. Between from_s and
// to_s a fault: every point mapped 20 m off (a mis-identified bundle), or each
// corner given its neighbour's point (a scrambled one).
struct TagCornerFeed {
  enum class Fault { kNone, kMisidentified, kScrambled };
  const Scene& scene;
  Pose T_W_IR;
  Fault fault = Fault::kNone;
  double from_s = 0.0, to_s = 0.0;
  std::vector<std::pair<double, std::vector<double>>> anchors;  // the window's, by frame

  void operator()(SlidingWindowEstimator& window, TimeNs t) {
    const double t_s = ns_to_seconds(t);
    if (const std::vector<double>* a = window.window_state(StateKind::kWorldAnchor.name))
      anchors.emplace_back(t_s, *a);
    CameraCalibration camera;
    camera.intrinsics = Eigen::Vector4d(430.0, 430.0, 424.0, 240.0);
    const CameraModel model(camera);
    const Pose T_IR_imu = scene.path.state(t_s).T_world_body;
    const Pose T_cam_imu = scene.rig.T_left_imu;
    std::vector<std::pair<Eigen::Vector2d, Eigen::Vector3d>> corners;  // pixel, p_W
    for (std::size_t i = 0; i < scene.landmarks.size() && corners.size() < 16; i += 7) {
      const Eigen::Vector3d p_cam = T_cam_imu * (T_IR_imu.inverse() * scene.landmarks[i]);
      if (p_cam.z() < 1.0 || p_cam.z() > 15.0) continue;
      const auto pixel = model.project(p_cam);
      if (!pixel || pixel->x() < 0 || pixel->y() < 0 || pixel->x() > 848 || pixel->y() > 480)
        continue;
      corners.emplace_back(*pixel, T_W_IR * scene.landmarks[i]);
    }
    const bool faulty = t_s >= from_s && t_s < to_s;
    for (std::size_t k = 0; k < corners.size(); ++k) {
      Eigen::Vector3d p_W = corners[k].second;
      if (faulty && fault == Fault::kMisidentified) p_W += Eigen::Vector3d(20.0, 0.0, 0.0);
      if (faulty && fault == Fault::kScrambled) p_W = corners[(k + 1) % corners.size()].second;
      window.add_measurement(
          "tags", t, BundleTagMeasurement::of(corners[k].first, p_W, T_cam_imu, camera).encode());
    }
  }
  std::optional<std::vector<double>> last_anchor() const {
    if (anchors.empty()) return std::nullopt;
    return anchors.back().second;
  }
};

// Tags inside the window (issue 32): corners of mapped points in a world frame
// W that differs from IR by a yaw and a translation, seen exactly by the left
// camera; anchored_bundle_tag ties each keyframe's pose and IR's world anchor,
// one state of the window (zero at the start), which the window solves for.
TEST(SlidingWindowEstimator, TagCornersRecoverTheWorldAnchorOfTheOdometryFrame) {
  auto registries = make_registries();
  const auto settings_of = [&](const std::string& extra) {
    return window_settings_with(*registries, extra);
  };
  const SlidingWindowSettings with_tags =
      settings_of(", {type: anchored_bundle_tag, source: tags, sigma: 0.5}");
  const std::array<double, 4> anchor_truth{2.0, -1.0, 0.5, 0.3};  // T_W_IR: 0.3 rad of yaw
  const Pose T_W_IR = anchor_pose(anchor_truth);
  std::optional<std::vector<double>> anchor;
  std::optional<TagCornerFeed> feed;
  const auto feed_of = [&](const Scene& scene) {
    feed.emplace(TagCornerFeed{scene, T_W_IR, TagCornerFeed::Fault::kNone, 0.0, 0.0, {}});
    return [&](SlidingWindowEstimator& window, TimeNs t) {
      (*feed)(window, t);
      anchor = feed->last_anchor();
    };
  };
  // The anchor's position and yaw errors after a run.
  const auto anchor_error = [&] {
    EXPECT_TRUE(anchor.has_value());
    if (!anchor) return std::pair<double, double>{1e9, 1e9};
    const Eigen::Vector3d p((*anchor)[0], (*anchor)[1], (*anchor)[2]);
    return std::pair<double, double>{
        (p - T_W_IR.p).norm(),
        std::abs(std::remainder((*anchor)[3] - anchor_truth[3], 2.0 * M_PI))};
  };
  constexpr double kEnd = 8.0;

  // Exact measurements: the solve's own precision is what is left.
  const Scene exact = make_scene(false);
  const RunResult r =
      run(exact, with_tags, 0.0, kEnd, 0.0, 0.0, -1.0, {}, registries.get(), feed_of(exact));
  const auto [exact_m, exact_rad] = anchor_error();
  std::printf("exact: world anchor off by %.2e m, %.2e rad (%ld corners)\n", exact_m, exact_rad,
              r.statistics.measurements_attached);
  EXPECT_GT(r.statistics.measurements_attached, 200);
  EXPECT_EQ(r.statistics.reinitializations, 0);
  EXPECT_LT(exact_m, 1e-4);
  EXPECT_LT(exact_rad, 1e-5);
  EXPECT_LT(r.max_position_error, 1e-3) << "exact corners agree with the IR poses";

  // Sensor noise (IMU, 0.5 px features), exact corners: the world poses are
  // the corners', so the anchor's error is the IR poses' error against the
  // truth, which the start prior and the window's drift set. Bound: the drift
  // of the same window without the corners on the same flight (position and
  // rotation), which the corners can only reduce.
  const Scene noisy = make_scene(true);
  anchor.reset();
  const RunResult tags =
      run(noisy, with_tags, 0.5, kEnd, 0.0, 0.0, -1.0, {}, registries.get(), feed_of(noisy));
  const auto [noisy_m, noisy_rad] = anchor_error();
  anchor.reset();
  const RunResult plain =
      run(noisy, settings_of(""), 0.5, kEnd, 0.0, 0.0, -1.0, {}, registries.get(), feed_of(noisy));
  EXPECT_FALSE(anchor.has_value()) << "without the factor no anchor state is held";
  std::printf(
      "noisy: world anchor off by %.2e m, %.2e rad; the window without tags drifts "
      "%.2e m, %.2e rad (max)\n",
      noisy_m, noisy_rad, plain.max_position_error, plain.max_rotation_error);
  EXPECT_LT(noisy_m, plain.max_position_error);
  EXPECT_LT(noisy_rad, plain.max_rotation_error);
}

// A mis-identified bundle (mapped 20 m off) and a scrambled one (each corner
// given another's point) for 0.6 s in a stream of exact corners: the tag gate
// drops their keyframes (20 m is beyond any drift SVIO can have made since the
// last tags; the scrambled corners fit no anchor near the window's), and the
// anchor moves by no more than the gate's allowance (min_drift_m + drift_fraction x
// the path since the last tags); it ends where the clean run's does.
TEST(SlidingWindowEstimator, AWrongBundleIsDroppedAndTheAnchorHolds) {
  auto registries = make_registries();
  const SlidingWindowSettings with_tags =
      window_settings_with(*registries, ", {type: anchored_bundle_tag, source: tags, sigma: 0.5}");
  const Pose T_W_IR = anchor_pose({2.0, -1.0, 0.5, 0.3});
  const Scene scene = make_scene(false);
  constexpr double kEnd = 7.0, kFrom = 5.0, kTo = 5.6;
  const auto run_with = [&](TagCornerFeed::Fault fault) {
    TagCornerFeed feed{scene, T_W_IR, fault, kFrom, kTo, {}};
    const RunResult r = run(scene, with_tags, 0.0, kEnd, 0.0, 0.0, -1.0, {}, registries.get(),
                            [&](SlidingWindowEstimator& w, TimeNs t) { feed(w, t); });
    return std::pair<RunResult, TagCornerFeed>{r, feed};
  };
  const auto [clean, clean_feed] = run_with(TagCornerFeed::Fault::kNone);
  EXPECT_EQ(clean.statistics.tag_keyframes_dropped, 0);
  EXPECT_EQ(clean.statistics.tag_reanchors, 0);
  // The path since the last corners taken is at most the flight's from a
  // keyframe interval before the fault to its end.
  double path_m = 0.0;
  for (double t = kFrom - 0.5; t < kTo; t += 0.01)
    path_m +=
        (scene.path.state(t + 0.01).T_world_body.p - scene.path.state(t).T_world_body.p).norm();
  const double allowance =
      with_tags.tag_gate.min_drift_m + with_tags.tag_gate.drift_fraction * path_m;
  for (const auto fault :
       {TagCornerFeed::Fault::kMisidentified, TagCornerFeed::Fault::kScrambled}) {
    const auto [r, feed] = run_with(fault);
    EXPECT_GE(r.statistics.tag_keyframes_dropped, 1) << static_cast<int>(fault);
    // The anchor before the fault, and its largest move from there on.
    std::vector<double> before;
    double moved = 0.0;
    for (const auto& [t_s, a] : feed.anchors) {
      if (t_s < kFrom) before = a;
      if (t_s < kFrom || before.empty()) continue;
      const Pose T_before = anchor_pose({before[0], before[1], before[2], before[3]});
      const Pose T_now = anchor_pose({a[0], a[1], a[2], a[3]});
      moved = std::max(moved, (T_now.p - T_before.p).norm());
    }
    std::printf("fault %d: %ld keyframes dropped, %ld re-anchors, the anchor moved %.2e m\n",
                static_cast<int>(fault), r.statistics.tag_keyframes_dropped,
                r.statistics.tag_reanchors, moved);
    EXPECT_LT(moved, allowance);
    ASSERT_TRUE(feed.last_anchor() && clean_feed.last_anchor());
    const std::vector<double> a = *feed.last_anchor();
    const std::vector<double> c = *clean_feed.last_anchor();
    EXPECT_LT(Eigen::Vector3d(a[0] - c[0], a[1] - c[1], a[2] - c[2]).norm(), 1e-3);
    EXPECT_LT(r.max_position_error, 1e-3) << "the IR poses are not pulled";
  }
}

}  // namespace
}  // namespace fmc
