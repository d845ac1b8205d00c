// The KLT frontend on a rendered flight: feature counts within the grid's
// bounds, tracks that follow the true motion to sub-pixel accuracy, keyframes
// by parallax, and the two stereo matching modes.
#include "frontends/stereo_klt_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "core/so3.hpp"
#include "sim/bridge_renderer.hpp"
#include "sim/flight_simulation.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

class KltTracker : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    flight_ = std::make_unique<SimulatedFlight>(
        read_simulation_config(
            ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_cloudy.yaml")),
        12.0);
  }
  static void TearDownTestSuite() { flight_.reset(); }
  static inline std::unique_ptr<SimulatedFlight> flight_;
};

// Distance in pixels (focal 430) of normalized point b from the epipolar line
// of normalized point a, for cameras at T_world_a and T_world_b.
double epipolar_px(const Eigen::Vector2d& a, const Pose& T_world_a, const Eigen::Vector2d& b,
                   const Pose& T_world_b) {
  const Pose T_b_a = T_world_b.inverse() * T_world_a;
  const Eigen::Matrix3d E = hat(T_b_a.p) * T_b_a.q.toRotationMatrix();
  const Eigen::Vector3d line = E * a.homogeneous();
  return 430.0 * std::abs(b.homogeneous().dot(line)) / line.head<2>().norm();
}

// The distance along a feature's left ray to a surface, when the point lies
// inside it: at an occluding contour the two cameras see different points,
// and no single depth is the truth (this also leaves out far ground at grazing
// view, whose depth changes fast). Nothing for the sky and for contours.
std::optional<double> interior_distance(const BridgeRenderer& renderer, const Pose& T_world_left,
                                        const Eigen::Vector2d& left_normalized) {
  const auto distance =
      renderer.distance_along(T_world_left.p, T_world_left.q * left_normalized.homogeneous());
  if (!distance) return std::nullopt;
  for (const auto& [dx, dy] : {std::pair{-3, 0}, {3, 0}, {0, -3}, {0, 3}}) {
    const Eigen::Vector2d n = left_normalized + Eigen::Vector2d(dx, dy) / 430.0;
    const auto d = renderer.distance_along(T_world_left.p, T_world_left.q * n.homogeneous());
    if (!d || std::abs(*d - *distance) >= 0.05 * *distance) return std::nullopt;
  }
  return distance;
}

// Tracks in time and stereo matches agree with the true geometry: each
// feature lies on the epipolar line of its previous position (true motion)
// and of its match in the other camera (true extrinsics). This checks the
// tracking without triangulating anything.
TEST_F(KltTracker, TracksFollowTheTrueMotion) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  StereoKltTracker tracker(KltTrackerSettings{}, left, right);
  constexpr std::size_t kFirst = 240, kFrames = 40;  // 8-9.3 s: climbing and moving
  std::map<long, Eigen::Vector2d> previous;
  Pose previous_pose;
  std::vector<double> temporal, stereo;
  int keyframes = 0;
  for (std::size_t f = kFirst; f < kFirst + kFrames; ++f) {
    const auto [l, r] = flight_->render_stereo(f);
    const FrameFeatures frame = tracker.track(flight_->frame_stamp(f), l, r);
    if (f > kFirst) keyframes += frame.keyframe;
    int in_left = 0;
    const Pose T_wl = flight_->camera_pose(f, 0), T_wr = flight_->camera_pose(f, 1);
    std::map<long, Eigen::Vector2d> now;
    for (const auto& feature : frame.features) {
      if (feature.left && feature.right)
        stereo.push_back(
            epipolar_px(*feature.left_normalized, T_wl, *feature.right_normalized, T_wr));
      if (!feature.left) continue;
      ++in_left;
      now[feature.id] = *feature.left_normalized;
      const auto it = previous.find(feature.id);
      if (it != previous.end())
        temporal.push_back(epipolar_px(it->second, previous_pose, *feature.left_normalized, T_wl));
    }
    previous = now;
    previous_pose = T_wl;
    EXPECT_LE(in_left, 200) << "frame " << f;
    EXPECT_GE(in_left, 100) << "frame " << f;  // replenished towards 150
    EXPECT_GT(frame.stereo_matches, 50) << "frame " << f;
  }
  ASSERT_GT(temporal.size(), 3000u);
  ASSERT_GT(stereo.size(), 2000u);
  const auto percentile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(q * (v.size() - 1))];
  };
  std::printf(
      "epipolar distance: in time median %.3f px, 90th %.3f px (%zu); stereo median %.3f "
      "px, 90th %.3f px (%zu); %d keyframes\n",
      percentile(temporal, 0.5), percentile(temporal, 0.9), temporal.size(),
      percentile(stereo, 0.5), percentile(stereo, 0.9), stereo.size(), keyframes);
  // KLT on textures band-limited at the pixel, 2-8 DN noise: a tenth of a
  // pixel for most. The tail is corners on occluding contours (tree crowns
  // against the far background), which move unlike any point, and corners of
  // noise; with detection on pyramid level 1 above the noise floor measured
  // 0.06 / 0.29 px in time, 0.12 / 0.56 px stereo (at level 0 without the
  // floor the 90th percentiles were ~1.0 and ~0.8 px).
  EXPECT_LT(percentile(temporal, 0.5), 0.15);
  EXPECT_LT(percentile(temporal, 0.9), 0.6);
  EXPECT_LT(percentile(stereo, 0.5), 0.25);
  EXPECT_LT(percentile(stereo, 0.9), 1.0);
  EXPECT_GE(keyframes, 1);
}

// Stereo depth is only as good as the disparity: a systematic disparity error
// of 0.04 px is a 0.5 % depth (and SVIO scale) error at 5 m (disparity
// 430 * 0.095 / 5 = 8 px). Each match is checked against the scene's true
// surface: the left pixel's ray meets it at X (ray-cast in the renderer's
// world), X projects into the right camera, and the matched right pixel
// should sit there.
TEST_F(KltTracker, StereoMatchesHaveNoDisparityBias) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  const BridgeRenderer renderer(flight_->world(), flight_->config().render);
  KltTrackerSettings settings;
  settings.stereo_matching = KltTrackerSettings::StereoMatching::kEveryFrame;
  StereoKltTracker tracker(settings, left, right);
  std::vector<double> along, across;
  int contours = 0;
  for (std::size_t f = 240; f < 300; f += 6) {
    const auto [l, r] = flight_->render_stereo(f);
    const FrameFeatures frame = tracker.track(flight_->frame_stamp(f), l, r);
    const Pose T_wl = flight_->camera_pose(f, 0), T_wr = flight_->camera_pose(f, 1);
    for (const auto& feature : frame.features) {
      if (!feature.left || !feature.right) continue;
      const Eigen::Vector3d ray = T_wl.q * feature.left_normalized->homogeneous();
      if (!renderer.distance_along(T_wl.p, ray)) continue;
      const auto distance = interior_distance(renderer, T_wl, *feature.left_normalized);
      if (!distance) {
        ++contours;
        continue;
      }
      const Eigen::Vector3d X = T_wl.p + *distance * ray.normalized();
      const Eigen::Vector3d in_right = T_wr.inverse() * X;
      const Eigen::Vector2d expected = in_right.head<2>() / in_right.z();
      const Eigen::Vector2d error = 430.0 * (*feature.right_normalized - expected);
      if (error.norm() > 1.0) continue;  // occluding contours, mismatches
      along.push_back(error.x());        // the baseline is along x
      across.push_back(error.y());
    }
  }
  ASSERT_GT(along.size(), 300u);
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
  };
  std::printf(
      "stereo error against the true surface (%zu matches; %d left out, depth not "
      "smooth within 3 px): "
      "along the baseline median %+.4f px, mean %+.4f px; across median %+.4f px, "
      "mean %+.4f px\n",
      along.size(), contours, median(along), mean(along), median(across), mean(across));
  // Measured: +0.010 px median, +0.03 px mean (the mean carries the tail up
  // to 1 px). 0.03 px is a 0.4 % depth error at 5 m.
  EXPECT_LT(std::abs(median(along)), 0.03);
  EXPECT_LT(std::abs(mean(along)), 0.06);
  EXPECT_LT(std::abs(median(across)), 0.03);
}

// Stereo matches beyond 2 px of the true surface's disparity, per tracker,
// over consecutive frames of `flight` (points inside a surface only).
struct StereoAccount {
  int matches = 0, gross = 0;
};
std::vector<StereoAccount> stereo_accounts(const SimulatedFlight& flight, std::size_t first,
                                           std::size_t last,
                                           const std::vector<KltTrackerSettings>& variants) {
  const CameraModel left(flight.config().cameras.cameras[0]);
  const CameraModel right(flight.config().cameras.cameras[1]);
  const BridgeRenderer renderer(flight.world(), flight.config().render);
  const Pose T_right_left = flight.config().cameras.cameras[1].T_cam_imu *
                            flight.config().cameras.cameras[0].T_cam_imu.inverse();
  std::vector<StereoKltTracker> trackers;
  for (const auto& v : variants) trackers.emplace_back(v, left, right, T_right_left);
  std::vector<StereoAccount> out(variants.size());
  for (std::size_t f = first; f < last; ++f) {
    const auto [l, r] = flight.render_stereo(f);
    const Pose T_wl = flight.camera_pose(f, 0), T_wr = flight.camera_pose(f, 1);
    for (std::size_t k = 0; k < trackers.size(); ++k) {
      const FrameFeatures frame = trackers[k].track(flight.frame_stamp(f), l, r);
      for (const auto& feature : frame.features) {
        if (!feature.left || !feature.right) continue;
        const Eigen::Vector3d ray = T_wl.q * feature.left_normalized->homogeneous();
        const auto distance = interior_distance(renderer, T_wl, *feature.left_normalized);
        if (!distance) continue;
        const Eigen::Vector3d in_right = T_wr.inverse() * (T_wl.p + *distance * ray.normalized());
        const double error = 430.0 * (feature.right_normalized->x() - in_right.x() / in_right.z());
        ++out[k].matches;
        out[k].gross += std::abs(error) > 2.0;
      }
    }
  }
  return out;
}

// In the turn at 10 m of the sunny Zigzag (200-203 s, up to 40 deg/s, the far
// field in view) every-frame matching seeds each match with the last
// disparity; checked back from where it came from, a wrong one stays.
// Checked back independently (from the match, through the pyramid) it goes.
TEST(KltStereoCheck, AnIndependentBackCheckDropsKeptMismatches) {
  const SimulatedFlight flight(read_simulation_config(ConfigNode::load_file(
                                   std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_sunny.yaml")),
                               204.0);
  KltTrackerSettings seeded;
  seeded.stereo_matching = KltTrackerSettings::StereoMatching::kEveryFrame;
  KltTrackerSettings independent = seeded;
  independent.independent_back_check = true;
  KltTrackerSettings gated = independent;
  gated.stereo_min_baseline_information = 0.2;
  const auto accounts = stereo_accounts(flight, 6000, 6090, {seeded, independent, gated});
  std::printf(
      "stereo matches beyond 2 px: seeded back check %d of %d, independent %d of %d, "
      "and no match along horizontal edges %d of %d\n",
      accounts[0].gross, accounts[0].matches, accounts[1].gross, accounts[1].matches,
      accounts[2].gross, accounts[2].matches);
  ASSERT_GT(accounts[1].matches, 1000);
  ASSERT_GT(accounts[2].matches, 1000);
  EXPECT_LT(accounts[1].gross * accounts[0].matches, accounts[0].gross * accounts[1].matches);
  EXPECT_LT(accounts[2].gross * accounts[1].matches, accounts[1].gross * accounts[2].matches);
}

// Matches moved onto their epipolar curves: a slide along an oblique edge no
// longer shows as disparity (same turn).
TEST(KltStereoCheck, SnappingToTheEpipolarCurveRemovesSlides) {
  const SimulatedFlight flight(read_simulation_config(ConfigNode::load_file(
                                   std::string(FMC_SOURCE_DIR) + "/configs/sim/zigzag_sunny.yaml")),
                               204.0);
  KltTrackerSettings seeded;
  seeded.stereo_matching = KltTrackerSettings::StereoMatching::kEveryFrame;
  KltTrackerSettings snapped = seeded;
  snapped.stereo_epipolar_snap = true;
  const auto accounts = stereo_accounts(flight, 6000, 6090, {seeded, snapped});
  std::printf("stereo matches beyond 2 px: 2D matches %d of %d, on the epipolar curve %d of %d\n",
              accounts[0].gross, accounts[0].matches, accounts[1].gross, accounts[1].matches);
  ASSERT_GT(accounts[1].matches, 0.9 * accounts[0].matches);
  // Fewer by at least a fifth (measured 6.0 % -> 3.5 %; stereo_truth over
  // 198-212 s, kept matches: 5.1 % -> 3.2 %).
  EXPECT_LT(accounts[1].gross * accounts[0].matches, 0.8 * accounts[0].gross * accounts[1].matches);
  // Without the rig's extrinsic the option is a clear error.
  const CameraModel camera(flight.config().cameras.cameras[0]);
  EXPECT_THROW(StereoKltTracker(snapped, camera, camera), ConfigError);
}

// The baseline information of a window: full at a corner and along a
// vertical edge (its x position is measured), the eigenvalue ratio along a
// horizontal one, nothing on a flat patch.
TEST(KltStereoCheck, BaselineInformationIsLowOnlyAlongHorizontalEdges) {
  const double kLambda = 1e4, kEpsilon = 1e2;
  EXPECT_NEAR(baseline_information_ratio(Eigen::Matrix2d::Identity() * kLambda), 1.0, 1e-12);
  EXPECT_NEAR(baseline_information_ratio(Eigen::Vector2d(kLambda, kEpsilon).asDiagonal()), 1.0,
              1e-12);
  EXPECT_NEAR(baseline_information_ratio(Eigen::Vector2d(kEpsilon, kLambda).asDiagonal()),
              kEpsilon / kLambda, 1e-12);
  EXPECT_EQ(baseline_information_ratio(Eigen::Matrix2d::Zero()), 0.0);
  // An edge at 45 degrees: x is half-measured.
  const Eigen::Vector2d normal = Eigen::Vector2d(1.0, 1.0).normalized();
  const Eigen::Matrix2d diagonal = kLambda * normal * normal.transpose() +
                                   kEpsilon * Eigen::Vector2d(-normal.y(), normal.x()) *
                                       Eigen::Vector2d(-normal.y(), normal.x()).transpose();
  EXPECT_NEAR(baseline_information_ratio(diagonal), 2.0 * kEpsilon / (kLambda + kEpsilon), 1e-9);
  // From an image: horizontal stripes (gradient along y) and vertical ones.
  cv::Mat horizontal(64, 64, CV_8UC1), vertical(64, 64, CV_8UC1);
  for (int v = 0; v < 64; ++v) {
    for (int u = 0; u < 64; ++u) {
      horizontal.at<unsigned char>(v, u) =
          static_cast<unsigned char>(128 + 100 * std::sin(v * 0.7));
      vertical.at<unsigned char>(v, u) = static_cast<unsigned char>(128 + 100 * std::sin(u * 0.7));
    }
  }
  EXPECT_LT(baseline_information_ratio(klt_structure_tensor(horizontal, {32, 32}, 21)), 1e-6);
  EXPECT_NEAR(baseline_information_ratio(klt_structure_tensor(vertical, {32, 32}, 21)), 1.0, 1e-9);
}

TEST_F(KltTracker, EveryFrameMatchingKeepsMoreStereoMatches) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  KltTrackerSettings every;
  every.stereo_matching = KltTrackerSettings::StereoMatching::kEveryFrame;
  StereoKltTracker bootstrap(KltTrackerSettings{}, left, right), rematch(every, left, right);
  int matches_bootstrap = 0, matches_every = 0;
  for (std::size_t f = 300; f < 315; ++f) {
    const auto [l, r] = flight_->render_stereo(f);
    matches_bootstrap = bootstrap.track(flight_->frame_stamp(f), l, r).stereo_matches;
    matches_every = rematch.track(flight_->frame_stamp(f), l, r).stereo_matches;
  }
  EXPECT_GE(matches_every, matches_bootstrap);
  EXPECT_GT(matches_every, 100);
}

// A pure rotation moves every feature but makes none triangulable: with the
// gyro's rotation given, the keyframe parallax is measured after removing it
// (VINS-Mono's compensated parallax), so turning in place does not make every
// frame a keyframe; without it, it does.
TEST_F(KltTracker, RotationCompensatedParallaxIgnoresTurningInPlace) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  const BridgeRenderer renderer(flight_->world(), flight_->config().render);
  // Under the first span, 4 m up, yawing at 20 deg/s (the flights' turn rate).
  const Pose T_cam1_cam0 = flight_->camera_pose(0, 1).inverse() * flight_->camera_pose(0, 0);
  const Pose T_world_start = flight_->camera_pose(300, 0);
  const auto camera_at = [&](int k) {
    const double yaw = k * (20.0 * M_PI / 180.0) / 30.0;
    // Yaw about the world's vertical through the camera centre.
    return Pose(
        T_world_start.p,
        Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) * T_world_start.q);
  };
  int keyframes[2] = {0, 0};
  for (const bool compensated : {false, true}) {
    StereoKltTracker tracker(KltTrackerSettings{}, left, right);
    Pose T_world_keyframe = camera_at(0);
    for (int k = 0; k < 45; ++k) {
      const Pose T_world_left = camera_at(k);
      const cv::Mat l = renderer.render(left, T_world_left, 0.0, 11 + k);
      const cv::Mat r = renderer.render(right, T_world_left * T_cam1_cam0.inverse(), 0.0, 97 + k);
      const Eigen::Matrix3d R_now_keyframe =
          (T_world_left.q.conjugate() * T_world_keyframe.q).toRotationMatrix();
      const FrameFeatures out =
          tracker.track(k * 33333333LL, l, r, compensated ? &R_now_keyframe : nullptr);
      if (k == 0) continue;
      if (out.keyframe) {
        ++keyframes[compensated];
        T_world_keyframe = T_world_left;
      }
    }
  }
  std::printf("turning in place 1.5 s: %d keyframes uncompensated, %d compensated\n", keyframes[0],
              keyframes[1]);
  // 30 degrees of yaw sweep ~220 px: a keyframe every ~10 px without the
  // gyro, none by parallax with it (track-ratio keyframes may remain).
  EXPECT_GE(keyframes[0], 10);
  EXPECT_LE(keyframes[1], 3);
}

// In a turn beside the deck at 10 m (S-shaped sunny, seed 5, 162 s) six of
// 60 tracks slide along the deck's top edge against the sky, 45-76 px off the
// rotation after 11 degrees, while the rest follow it within a pixel: the six
// lift the mean by 6 px (of the 10 px threshold), not the median or the
// trimmed mean.
TEST(KltParallax, TheMedianAndTrimmedMeanIgnoreAFewSlidingTracks) {
  using Statistic = KltTrackerSettings::ParallaxStatistic;
  std::vector<double> parallax(54, 0.8);
  for (const double slide : {45.0, 51.0, 64.0, 65.0, 75.0, 76.0}) parallax.push_back(slide);
  EXPECT_NEAR(keyframe_parallax(parallax, Statistic::kMean), (54 * 0.8 + 376.0) / 60, 1e-12);
  EXPECT_DOUBLE_EQ(keyframe_parallax(parallax, Statistic::kMedian), 0.8);
  // 20 % of 60 = 12 dropped at each end: all six slides go.
  EXPECT_NEAR(keyframe_parallax(parallax, Statistic::kTrimmedMean, 0.2), 0.8, 1e-12);
  // 5 % = 3 at each end: three slides stay in the 54 values kept.
  EXPECT_NEAR(keyframe_parallax(parallax, Statistic::kTrimmedMean, 0.05),
              (51 * 0.8 + 45.0 + 51.0 + 64.0) / 54, 1e-12);
  // Forward flight: parallax spread by depth; the trimmed mean stays between
  // the median and the mean of a skewed spread.
  const std::vector<double> spread = {1, 2, 2, 3, 3, 3, 4, 4, 5, 6, 8, 12, 20, 30, 40};
  const double trimmed = keyframe_parallax(spread, Statistic::kTrimmedMean, 0.2);
  EXPECT_NEAR(trimmed, (3 + 3 + 3 + 4 + 4 + 5 + 6 + 8 + 12) / 9.0, 1e-12);
  EXPECT_GT(trimmed, keyframe_parallax(spread, Statistic::kMedian));
  EXPECT_LT(trimmed, keyframe_parallax(spread, Statistic::kMean));
  EXPECT_DOUBLE_EQ(keyframe_parallax({3.0, 1.0, 2.0}, Statistic::kMedian), 2.0);
  EXPECT_DOUBLE_EQ(keyframe_parallax({3.0, 1.0, 2.0}, Statistic::kMean), 2.0);
  EXPECT_DOUBLE_EQ(keyframe_parallax({3.0, 1.0, 2.0}, Statistic::kTrimmedMean, 0.2), 2.0);
  for (const auto statistic : {Statistic::kMean, Statistic::kMedian, Statistic::kTrimmedMean})
    EXPECT_EQ(keyframe_parallax({}, statistic), 0.0);
}

// The estimator has the last word on keyframes: the parallax reference
// follows set_keyframe, both when it adds a keyframe the tracker did not ask
// for (a maximum interval) and when it drops one the tracker asked for (a
// diverged solve).
TEST_F(KltTracker, ParallaxIsFromTheKeyframeTheEstimatorKept) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  // Frames 200-350 (6.7-11.7 s): the flight moves a few px per frame.
  std::vector<std::pair<cv::Mat, cv::Mat>> images;
  std::vector<TimeNs> stamps;
  for (std::size_t f = 200; f < 350; f += 6) {
    images.push_back(flight_->render_stereo(f));
    stamps.push_back(flight_->frame_stamp(f));
  }
  const auto run = [&](const double parallax_px, const auto& decide) {
    KltTrackerSettings settings;
    settings.keyframe_parallax_px = parallax_px;
    settings.keyframe_min_track_ratio = 0.0;  // keyframes by parallax only
    StereoKltTracker tracker(settings, left, right);
    std::vector<FrameFeatures> frames;
    for (std::size_t k = 0; k < images.size(); ++k) {
      frames.push_back(tracker.track(stamps[k], images[k].first, images[k].second));
      if (const auto keyframe = decide(frames.size() - 1, frames.back().keyframe))
        tracker.set_keyframe(frames.back().t, *keyframe);
    }
    return frames;
  };
  const auto own = run(1e9, [](std::size_t, bool) { return std::optional<bool>(); });
  ASSERT_GT(own.back().parallax_px, 5.0) << "the test needs motion";
  // A keyframe added at frame 12: parallax starts again from it.
  const auto added = run(1e9, [](std::size_t i, bool) {
    return i == 12 ? std::optional<bool>(true) : std::optional<bool>();
  });
  for (std::size_t i = 0; i <= 12; ++i) EXPECT_DOUBLE_EQ(added[i].parallax_px, own[i].parallax_px);
  EXPECT_LT(added[13].parallax_px, 0.5 * own[13].parallax_px);
  // Every keyframe the tracker asks for dropped: as if it had asked for none.
  const auto dropped = run(0.5 * own[3].parallax_px, [](std::size_t i, bool keyframe) {
    return i > 0 && keyframe ? std::optional<bool>(false) : std::optional<bool>();
  });
  int asked = 0;
  for (std::size_t i = 1; i < own.size(); ++i) {
    asked += dropped[i].keyframe;
    EXPECT_NEAR(dropped[i].parallax_px, own[i].parallax_px, 1e-6 + 1e-6 * own[i].parallax_px)
        << "frame " << i;
  }
  EXPECT_GT(asked, 5);
}

// Flying beside the bridge at 10 m, the top of the image is sky: a bright,
// uniform radiance with the sensor's shot noise (the simulator's sensor at
// 240 DN: sigma 7.9 DN), the bottom far ground of low contrast. A 3x3
// Shi-Tomasi response of that noise is as large as the ground's corners, so a
// quality level alone (per cell or per image) fills the sky with corners KLT
// cannot track (measured on the Zigzag flight: 44 % of tracks beside the
// bridge were RANSAC outliers). Detection on pyramid level 1 with the noise
// floor gives none there; the test also shows the failure without them.
// Blocks of `count` random grey levels in [grey_low, grey_high], 8-24 px,
// with their top-left corner in `where`.
void add_texture_blocks(cv::Mat* radiance, cv::RNG* rng, int count, const cv::Rect& where,
                        double grey_low, double grey_high) {
  for (int k = 0; k < count; ++k) {
    const int x = rng->uniform(where.x, where.x + where.width);
    const int y = rng->uniform(where.y, where.y + where.height);
    const int w = rng->uniform(8, 24), h = rng->uniform(8, 24);
    cv::rectangle(*radiance, cv::Rect(x, y, w, std::min(h, radiance->rows - y)),
                  cv::Scalar(rng->uniform(grey_low, grey_high)), -1);
  }
}

// Shot and read noise as the simulator's sensor (0.25 DN per electron, 1.5 DN).
cv::Mat expose_with_noise(const cv::Mat& radiance, cv::RNG* rng) {
  cv::Mat image(radiance.size(), CV_8UC1);
  for (int v = 0; v < image.rows; ++v)
    for (int u = 0; u < image.cols; ++u) {
      const float dn = radiance.at<float>(v, u);
      image.at<unsigned char>(v, u) =
          cv::saturate_cast<unsigned char>(dn + rng->gaussian(std::sqrt(0.25 * dn + 1.5 * 1.5)));
    }
  return image;
}

TEST_F(KltTracker, NoCornersOnSensorNoise) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  cv::RNG rng(7);
  // Below the horizon (row 240): blocks of 8-24 px at grey levels 70-130,
  // blurred like far ground (sigma 1.5 px).
  cv::Mat radiance(left.height(), left.width(), CV_32FC1, cv::Scalar(100.0));
  add_texture_blocks(&radiance, &rng, 600,
                     cv::Rect(0, 240, left.width() - 24, left.height() - 8 - 240), 70.0, 130.0);
  cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), 1.5);
  radiance(cv::Rect(0, 0, left.width(), 240)).setTo(240.0);
  const cv::Mat image = expose_with_noise(radiance, &rng);
  const auto corners_in_sky = [&](const KltTrackerSettings& settings, int* below) {
    StereoKltTracker tracker(settings, left, right);
    const FrameFeatures out = tracker.track(0, image, image);
    int in_sky = 0;
    *below = 0;
    for (const auto& f : out.features) {
      if (!f.left) continue;
      // The blur reaches ~5 px above the horizon; a corner's block one more.
      (f.left->y() < 232.0 ? in_sky : *below) += 1;
    }
    return in_sky;
  };
  int below = 0, below_plain = 0;
  KltTrackerSettings plain;
  plain.detection_level = 0;
  plain.noise_factor = 0.0;
  const int in_sky = corners_in_sky(KltTrackerSettings{}, &below);
  const int in_sky_plain = corners_in_sky(plain, &below_plain);
  std::printf("corners in the noise / in the texture: %d / %d (level 0, no floor: %d / %d)\n",
              in_sky, below, in_sky_plain, below_plain);
  EXPECT_EQ(in_sky, 0);
  EXPECT_GE(below, 60);         // most of the 12 textured cells' share (9 each)
  EXPECT_LE(below, 12 * 9);     // at most their share
  EXPECT_GE(in_sky_plain, 50);  // what the floor and the level remove
  // With the sky's share given to the textured cells: more corners, still
  // none in the sky, up to max_features.
  KltTrackerSettings redistributed;
  redistributed.redistribute_quota = true;
  int below_redistributed = 0;
  EXPECT_EQ(corners_in_sky(redistributed, &below_redistributed), 0);
  std::printf("with the sky's share redistributed: %d in the texture\n", below_redistributed);
  EXPECT_GE(below_redistributed, below + 40);
  EXPECT_LE(below_redistributed, redistributed.max_features);
}

TEST_F(KltTracker, NoCornersOnStraightEdges) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  const CameraModel right(flight_->config().cameras.cameras[1]);
  cv::RNG rng(11);
  // The deck's top against the sky, as beside the bridge at 10 m on a sunny
  // day: a dark band (grey 30) under a bright sky (240), its top a straight
  // edge slanting by 4 deg over the whole width, anti-aliased; below it, on
  // the left third, blocks of texture (real corners).
  cv::Mat radiance(left.height(), left.width(), CV_32FC1, cv::Scalar(240.0));
  const double slope = std::tan(4.0 * M_PI / 180.0);
  const auto edge_row = [&](double u) { return 200.0 + slope * u; };
  for (int v = 0; v < radiance.rows; ++v)
    for (int u = 0; u < radiance.cols; ++u)
      if (v > edge_row(u)) radiance.at<float>(v, u) = 30.0f;
  add_texture_blocks(&radiance, &rng, 300, cv::Rect(0, 300, 260, left.height() - 8 - 300), 40.0,
                     160.0);
  cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), 0.7);
  const cv::Mat image = expose_with_noise(radiance, &rng);
  const auto corners_on_edge = [&](const KltTrackerSettings& settings, int* in_texture) {
    StereoKltTracker tracker(settings, left, right);
    const FrameFeatures out = tracker.track(0, image, image);
    int on_edge = 0;
    *in_texture = 0;
    for (const auto& f : out.features) {
      if (!f.left) continue;
      // Detected on level 1 (2 px cells) with a 3x3 block: within 6 px.
      if (std::abs(f.left->y() - edge_row(f.left->x())) < 6.0) ++on_edge;
      if (f.left->x() < 250.0 && f.left->y() > 300.0) ++*in_texture;
    }
    return on_edge;
  };
  int in_texture = 0, in_texture_plain = 0;
  KltTrackerSettings ratio_test, plain;
  ratio_test.min_eigen_ratio = 0.05;
  plain.min_eigen_ratio = 0.0;
  const int on_edge = corners_on_edge(ratio_test, &in_texture);
  const int on_edge_plain = corners_on_edge(plain, &in_texture_plain);
  std::printf("corners on the edge / in the texture: %d / %d (no ratio test: %d / %d)\n", on_edge,
              in_texture, on_edge_plain, in_texture_plain);
  EXPECT_EQ(on_edge, 0);
  EXPECT_GE(on_edge_plain, 10);  // what the test removes
  // The texture keeps its corners: the cells it fills (two columns, two rows
  // of the 4x6 grid) get their share of 9 each.
  EXPECT_GE(in_texture, 25);
  EXPECT_GE(in_texture, in_texture_plain - 3);
}

// KLT's position along a straight edge is what its window cannot see: the
// noise shape keeps full weight across the edge and (nearly) none along it,
// and leaves a corner isotropic.
TEST(KltNoiseShape, WeakAlongAnEdgeAndIsotropicAtACorner) {
  const double angle = 0.3;  // the edge's normal, from the image x axis
  const Eigen::Vector2d normal(std::cos(angle), std::sin(angle)), along(-normal.y(), normal.x());
  cv::Mat edge(101, 101, CV_8UC1), corner(101, 101, CV_8UC1);
  for (int v = 0; v < 101; ++v) {
    for (int u = 0; u < 101; ++u) {
      const Eigen::Vector2d x(u - 50.0, v - 50.0);
      edge.at<unsigned char>(v, u) =
          cv::saturate_cast<unsigned char>(128.0 + 100.0 * std::tanh(normal.dot(x) / 1.5));
      corner.at<unsigned char>(v, u) = cv::saturate_cast<unsigned char>(
          128.0 + 100.0 * std::tanh(x.x() / 1.5) * std::tanh(x.y() / 1.5));
    }
  }
  const Eigen::Vector2d centre(50.0, 50.0);
  const Eigen::Matrix2d shape = klt_noise_shape(edge, centre, 21, 0.05);
  std::printf("edge: across %.4f, along %.4f\n", (shape * normal).norm(), (shape * along).norm());
  // Across: the strong eigenvector is the edge's normal (to rounding of the
  // 8-bit profile); along: the weak eigenvalue is that rounding's (measured
  // ratio 5e-4, weight sqrt(5e-4 / 0.05) = 0.10); 0.2 is a ratio 25 times
  // under the threshold.
  EXPECT_NEAR((shape * normal).norm(), 1.0, 0.01);
  EXPECT_LT((shape * along).norm(), 0.2);
  EXPECT_TRUE(klt_noise_shape(corner, centre, 21, 0.05).isIdentity());
  // Off (ratio 0) or in a flat image: isotropic.
  EXPECT_TRUE(klt_noise_shape(edge, centre, 21, 0.0).isIdentity());
  EXPECT_TRUE(
      klt_noise_shape(cv::Mat(101, 101, CV_8UC1, cv::Scalar(90)), centre, 21, 0.05).isIdentity());
}

TEST_F(KltTracker, BadInputIsAClearError) {
  const CameraModel left(flight_->config().cameras.cameras[0]);
  StereoKltTracker tracker(KltTrackerSettings{}, left, left);
  const cv::Mat small(240, 424, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(test::error_of([&] { tracker.track(5, small, small); }),
            "frame 5: the left image is not a 848x480 mono8 image");
  const std::string config = test::error_of([] {
    read_klt_tracker_settings(ConfigNode::parse("stereo_matching: sometimes\n", "svio.yaml"));
  });
  EXPECT_NE(config.find("svio.yaml:1: stereo_matching: expected bootstrap or every_frame"),
            std::string::npos)
      << config;
  const std::string statistic = test::error_of([] {
    read_klt_tracker_settings(ConfigNode::parse("keyframe:\n  parallax: mode\n", "svio.yaml"));
  });
  EXPECT_NE(statistic.find("svio.yaml:2: keyframe.parallax: expected mean, median or "
                           "trimmed_mean, got 'mode'"),
            std::string::npos)
      << statistic;
  const std::string trim = test::error_of([] {
    read_klt_tracker_settings(ConfigNode::parse(
        "keyframe:\n  parallax: trimmed_mean\n  parallax_trim: 0.5\n", "svio.yaml"));
  });
  EXPECT_NE(trim.find("svio.yaml:3: keyframe.parallax_trim: expected a fraction in [0, 0.5)"),
            std::string::npos)
      << trim;
  using Statistic = KltTrackerSettings::ParallaxStatistic;
  const auto statistic_of = [](const char* yaml) {
    return read_klt_tracker_settings(ConfigNode::parse(yaml, "s")).keyframe_parallax_statistic;
  };
  EXPECT_EQ(statistic_of("keyframe: {parallax: median}\n"), Statistic::kMedian);
  EXPECT_EQ(statistic_of("keyframe: {parallax: mean}\n"), Statistic::kMean);
  EXPECT_EQ(statistic_of("keyframe: {parallax: trimmed_mean}\n"), Statistic::kTrimmedMean);
  EXPECT_DOUBLE_EQ(
      read_klt_tracker_settings(ConfigNode::parse("keyframe: {parallax_trim: 0.1}\n", "s"))
          .keyframe_parallax_trim,
      0.1);
}

}  // namespace
}  // namespace fmc
