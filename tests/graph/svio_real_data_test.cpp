// SVIO on a real recording: EuRoC V1_01 (../shared/data/real/euroc_v101_micro),
// the first 4.7 s, the drone on the ground with its rotors spinning up (the
// ground truth moves under 3 mm), read with EuRoC's own sensor.yaml files and
// the pipeline's default svio: section. Skipped where the folder is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "core/config.hpp"
#include "core/euroc_calibration.hpp"
#include "factors/registries.hpp"
#include "frontends/euroc_dataset.hpp"
#include "frontends/sensor_stream.hpp"
#include "graph/svio/svio_odometry.hpp"

namespace fmc {
namespace {

const std::string kMicro = std::string(FMC_SHARED_DIR) + "/data/real/euroc_v101_micro";

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

class SvioOnRealEuroc : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kMicro + "/mav0/cam0/sensor.yaml"))
      GTEST_SKIP() << "real EuRoC V1_01 folder absent (" << kMicro << ")";
    calibration_ = *read_euroc_calibration(kMicro);
    const ConfigNode pipeline =
        ConfigNode::load_file(std::string(FMC_SOURCE_DIR) + "/configs/pipelines/fmc_svil.yaml");
    registries_ = make_registries();
    settings_ = read_svio_settings(pipeline["svio"], *registries_, 1);
    ground_truth_ = read_euroc_groundtruth(kMicro + "/mav0/state_groundtruth_estimate0/data.csv");
  }
  // The ground truth at (or just after) t.
  const GroundTruthState& truth_at(TimeNs t) const {
    return *std::lower_bound(ground_truth_.begin(), ground_truth_.end(), t,
                             [](const GroundTruthState& s, TimeNs v) { return s.t < v; });
  }

  EurocCalibration calibration_;
  std::unique_ptr<Registries> registries_;
  SvioSettings settings_;
  std::vector<GroundTruthState> ground_truth_;
};

TEST_F(SvioOnRealEuroc, StartsAtRestAndStaysThere) {
  SvioOdometry odometry(settings_, calibration_.cameras, calibration_.imu, *registries_);
  const auto stream = open_euroc_stream(kMicro);
  std::optional<TimeNs> first_image;
  std::vector<ImuSample> imu;
  std::vector<SvioEstimate> estimates;
  while (auto event = stream->next()) {
    if (event->kind == SensorEvent::Kind::kStereo && !first_image) first_image = event->stereo.t;
    if (event->kind == SensorEvent::Kind::kImu) imu.push_back(event->imu);
    for (SvioEstimate& e : odometry.process(*event)) estimates.push_back(std::move(e));
  }
  ASSERT_TRUE(odometry.initialized()) << "no stationary start on the real drone at rest";
  const StationaryInit& init = *odometry.initialization();
  const double start_s = ns_to_seconds(init.t - *first_image);
  std::printf("start %.2f s after the first image, %d tracks within %.2f px\n", start_s,
              init.tracks, init.track_motion_px);
  EXPECT_LT(start_s, 2.0);
  EXPECT_GE(init.tracks, settings_.initialization.min_tracks) << "the images took part";

  // Gravity: the accelerometer's mean against the true attitude's up in the
  // IMU frame; the accelerometer bias (|b_a| 0.075 m/s^2, 0.44 deg of g) is
  // what separates them.
  const GroundTruthState& truth = truth_at(init.t);
  const Eigen::Vector3d up_true = truth.T_world_body.q.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_estimated = init.q_IR_imu.conjugate() * Eigen::Vector3d::UnitZ();
  const double gravity_error_deg = angle_deg(up_true, up_estimated);
  std::printf("gravity direction %.3f deg off\n", gravity_error_deg);
  EXPECT_LT(gravity_error_deg, 1.0);

  // Gyro bias: the window's mean rate; its error is the mean of the readings'
  // noise (white noise and vibration), std sigma / sqrt(n) per axis with
  // sigma the readings' own spread over the window: within 3 of those.
  std::vector<ImuSample> window;
  for (const ImuSample& s : imu)
    if (s.t <= init.t &&
        s.t > init.t - static_cast<TimeNs>(settings_.initialization.window_s * 1e9))
      window.push_back(s);
  ASSERT_GT(window.size(), 100u);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), variance = Eigen::Vector3d::Zero();
  for (const ImuSample& s : window) mean += s.gyro / static_cast<double>(window.size());
  for (const ImuSample& s : window)
    variance += (s.gyro - mean).cwiseAbs2() / static_cast<double>(window.size() - 1);
  const Eigen::Vector3d sigma_of_mean = (variance / static_cast<double>(window.size())).cwiseSqrt();
  const Eigen::Vector3d bias_error = init.gyro_bias - truth.gyro_bias;
  std::printf("gyro bias error (%.4f, %.4f, %.4f) rad/s, bound 3 x (%.4f, %.4f, %.4f)\n",
              bias_error.x(), bias_error.y(), bias_error.z(), sigma_of_mean.x(), sigma_of_mean.y(),
              sigma_of_mean.z());
  for (int axis = 0; axis < 3; ++axis)
    EXPECT_LT(std::abs(bias_error[axis]), 3.0 * sigma_of_mean[axis]) << "axis " << axis;

  // Over the rest: within 2 cm of the start, slower than 0.05 m/s.
  ASSERT_GT(estimates.size(), 50u);
  double farthest = 0.0, fastest = 0.0;
  for (const SvioEstimate& e : estimates) {
    farthest = std::max(farthest, (e.state.T_IR_imu.p - estimates.front().state.T_IR_imu.p).norm());
    fastest = std::max(fastest, e.state.v_IR.norm());
    EXPECT_NE(e.health.health, SvioHealth::kDiverged) << "at " << e.t;
  }
  std::printf("%zu frames: at most %.4f m from the start, %.4f m/s\n", estimates.size(), farthest,
              fastest);
  EXPECT_LT(farthest, 0.02);
  EXPECT_LT(fastest, 0.05);
}

// The dynamic start on the same rest (svio.initialization.mode: dynamic): the
// visual-inertial alignment finds the drone still and gravity and the gyro
// bias as the stationary start does.
TEST_F(SvioOnRealEuroc, ADynamicStartFindsTheRestToo) {
  settings_.start_mode = SvioSettings::StartMode::kDynamic;
  SvioOdometry odometry(settings_, calibration_.cameras, calibration_.imu, *registries_);
  const auto stream = open_euroc_stream(kMicro);
  std::optional<TimeNs> first_image;
  while (auto event = stream->next()) {
    if (event->kind == SensorEvent::Kind::kStereo && !first_image) first_image = event->stereo.t;
    odometry.process(*event);
  }
  ASSERT_TRUE(odometry.dynamic_initialization().has_value()) << "no dynamic start";
  EXPECT_FALSE(odometry.initialization().has_value());
  const DynamicInit& init = *odometry.dynamic_initialization();
  std::printf("%s\n", describe(init).c_str());
  // One span of keyframes (1.5 s) after the first image, and its keyframe interval.
  EXPECT_LT(ns_to_seconds(init.t - *first_image),
            settings_.dynamic_initialization.span_s +
                settings_.dynamic_initialization.keyframe_interval_s);
  const GroundTruthState& truth = truth_at(init.t);
  const Eigen::Vector3d up_true = truth.T_world_body.q.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_estimated = init.q_IR_imu.conjugate() * Eigen::Vector3d::UnitZ();
  // The accelerometer bias is left to the window: 0.44 deg of the 1 deg.
  EXPECT_LT(angle_deg(up_true, up_estimated), 1.0);
  // Still: the ground truth moves under 0.016 m/s; 3 sigma of the solve beside it.
  EXPECT_LT(init.v_IR.norm(), 0.016 + 3.0 * std::sqrt(3.0) * init.velocity_sigma_mps);
  // The gyro bias from 1.5 s of rotations that are vibration only: within
  // the stationary start's bound (3 x 0.0058 rad/s on the worst axis).
  EXPECT_LT((init.gyro_bias - truth.gyro_bias).cwiseAbs().maxCoeff(), 0.0174);
}

// The left-right matches on the real images against EuRoC's calibration: the
// distance of each right point from its left point's epipolar line. A wrong
// extrinsic (0.1 deg is 0.8 px at 460 px) or a wrong distortion shows here.
TEST_F(SvioOnRealEuroc, StereoMatchesLieOnTheirEpipolarLines) {
  const CameraCalibration& left = calibration_.cameras.cameras[0];
  const CameraCalibration& right = calibration_.cameras.cameras[1];
  const Pose T_right_left = right.T_cam_imu * left.T_cam_imu.inverse();
  const CameraModel left_model(left), right_model(right);
  StereoKltTracker tracker(settings_.frontend, left_model, right_model, T_right_left);
  // E = [t]x R maps a left ray to its epipolar line in the right camera.
  Eigen::Matrix3d t_cross;
  const Eigen::Vector3d& t = T_right_left.p;
  t_cross << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d E = t_cross * T_right_left.q.toRotationMatrix();
  const auto stream = open_euroc_stream(kMicro);
  std::vector<double> residuals_px;
  while (auto event = stream->next()) {
    if (event->kind != SensorEvent::Kind::kStereo) continue;
    const FrameFeatures features =
        tracker.track(event->stereo.t, event->stereo.left, event->stereo.right);
    for (const TrackedFeature& f : features.features) {
      if (!f.left_normalized || !f.right_normalized) continue;
      const Eigen::Vector3d line = E * f.left_normalized->homogeneous();
      residuals_px.push_back(std::abs(f.right_normalized->homogeneous().dot(line)) /
                             line.head<2>().norm() * right.intrinsics[0]);
    }
  }
  ASSERT_GT(residuals_px.size(), 1000u);
  std::sort(residuals_px.begin(), residuals_px.end());
  const double median = residuals_px[residuals_px.size() / 2];
  std::printf("%zu stereo matches: epipolar residual median %.3f px, 90th percentile %.3f px\n",
              residuals_px.size(), median, residuals_px[residuals_px.size() * 9 / 10]);
  EXPECT_LT(median, 0.5);
}

}  // namespace
}  // namespace fmc
