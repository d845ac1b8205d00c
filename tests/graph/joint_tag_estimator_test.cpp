// Case 4's covariance is the spread of its estimates: corners with Gaussian
// noise of the configured sigma, solved many times, scatter as the reported
// covariance says, in position and in rotation (the rotation vector, not
// Ceres' half-angle quaternion tangent).
#include "graph/tags/joint_tag_estimator.hpp"

#include <gtest/gtest.h>

#include <random>

#include "core/camera_model.hpp"
#include "core/so3.hpp"
#include "frontends/tag_pose.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

// A bundle in the world's x-z plane at `centre`, facing -y.
TagBundle bundle_facing_minus_y(const Eigen::Vector3d& centre) {
  TagBundle bundle;
  bundle.name = "b";
  bundle.T_world_bundle =
      Pose(centre, Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX())));
  return bundle;
}

// The body `distance` from `target` at `angle` off the bundle's normal
// (raised by `rise` x distance), cameras (IMU z) towards the target.
Pose body_looking_at(const Eigen::Vector3d& target, double distance, double angle, double rise) {
  const Eigen::Vector3d eye =
      target + distance * Eigen::Vector3d(std::sin(angle), -std::cos(angle), rise);
  const Eigen::Vector3d z = (target - eye).normalized(),
                        x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  return Pose(eye, Eigen::Quaterniond(R));
}

TEST(JointTagEstimator, CovarianceMatchesTheMonteCarloSpread) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  // A 2x2 bundle of 160 mm tags (40 mm gaps) in the world's x-z plane, facing -y.
  TagMap map;
  TagBundle bundle = bundle_facing_minus_y(Eigen::Vector3d(0.0, 0.0, 1.5));
  int id = 0;
  for (const double x : {-0.1, 0.1}) {
    for (const double y : {-0.1, 0.1})
      bundle.tags.push_back(
          {id++, 0.16, Pose(Eigen::Vector3d(x, y, 0.0), Eigen::Quaterniond::Identity())});
  }
  map.bundles.push_back(bundle);
  // The body 2.5 m from the bundle at 25 deg.
  const Pose truth = body_looking_at(bundle.T_world_bundle.p, 2.5, 25.0 * M_PI / 180.0, 0.1);

  JointTagSettings settings;
  settings.corner_sigma_px = 0.25;
  settings.huber_px = 100.0;  // Gaussian noise only: least squares
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, settings.corner_sigma_px);
  const int trials = 400;
  std::vector<Vector6d> errors;
  Matrix6d reported = Matrix6d::Zero();
  for (int t = 0; t < trials; ++t) {
    std::vector<TagObservation> observations;
    for (int c = 0; c < 2; ++c) {
      const CameraModel model(chain.cameras[static_cast<std::size_t>(c)]);
      const Pose T_cam_world =
          chain.cameras[static_cast<std::size_t>(c)].T_cam_imu * truth.inverse();
      for (std::size_t k = 0; k < bundle.tags.size(); ++k) {
        TagObservation o;
        o.camera = c;
        o.bundle = 0;
        o.tag = k;
        o.detection.id = bundle.tags[k].id;
        const double h = 0.08, cx[4] = {-h, h, h, -h}, cy[4] = {-h, -h, h, h};
        for (int j = 0; j < 4; ++j) {
          const Eigen::Vector3d p_world =
              bundle.T_world_bundle *
              (bundle.tags[k].T_bundle_tag * Eigen::Vector3d(cx[j], cy[j], 0.0));
          const auto px = model.project(T_cam_world * p_world);
          ASSERT_TRUE(px.has_value());
          o.detection.corners[static_cast<std::size_t>(j)] =
              *px + Eigen::Vector2d(noise(rng), noise(rng));
          o.normalized[static_cast<std::size_t>(j)] =
              model.undistort(model.from_pixel(o.detection.corners[static_cast<std::size_t>(j)]));
        }
        observations.push_back(o);
      }
    }
    const JointTagEstimate e =
        estimate_joint_tag_pose(observations, map, chain, truth, {}, settings);
    ASSERT_TRUE(e.converged && e.has_covariance);
    Vector6d d;
    d.head<3>() = e.T_world_body.p - truth.p;
    d.tail<3>() = log_so3(e.T_world_body.q * truth.q.conjugate());  // world, left-multiplied
    errors.push_back(d);
    reported += e.covariance / trials;
  }
  Vector6d mean = Vector6d::Zero();
  for (const auto& d : errors) mean += d / trials;
  Matrix6d sample = Matrix6d::Zero();
  for (const auto& d : errors) sample += (d - mean) * (d - mean).transpose() / (trials - 1);
  // A variance from n samples has a relative standard error of sqrt(2 / n)
  // (7 % for 400): each diagonal within 25 % (3.5 standard errors).
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(sample(i, i) / reported(i, i), 1.0, 0.25)
        << (i < 3 ? "position" : "rotation") << " axis " << i % 3 << ": sample sigma "
        << std::sqrt(sample(i, i)) << ", reported " << std::sqrt(reported(i, i));
  }
}

// On a small planar target seen nearly face-on the corner cost has two
// minima (the planar ambiguity). Whichever start comes first, the least-cost
// minimum is the estimate and the other one sets the ambiguity ratio; a start
// that reaches one minimum alone says nothing about the other (infinity).
TEST(JointTagEstimator, TheLeastCostMinimumWinsAndTheOtherSetsTheAmbiguity) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  TagMap map;
  TagBundle bundle = bundle_facing_minus_y(Eigen::Vector3d(0.0, 0.0, 4.0));
  bundle.tags.push_back({0, 0.16, Pose()});
  map.bundles.push_back(bundle);
  // 6.5 m away at 10 degrees: the tag is 11 px wide in the left camera.
  const double angle = 10.0 * M_PI / 180.0;
  const Eigen::Vector3d target = bundle.T_world_bundle.p;
  const Eigen::Vector3d eye =
      target + 6.5 * Eigen::Vector3d(std::sin(angle), -std::cos(angle), 0.0);
  const Eigen::Vector3d z = (target - eye).normalized(),
                        x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  const Pose truth(eye, Eigen::Quaterniond(R));
  const CameraModel model(chain.cameras[0]);
  const Pose T_cam_world = chain.cameras[0].T_cam_imu * truth.inverse();
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.25);
  TagObservation o;
  o.detection.id = 0;
  const double h = 0.08, cx[4] = {-h, h, h, -h}, cy[4] = {-h, -h, h, h};
  for (std::size_t j = 0; j < 4; ++j) {
    const auto px =
        model.project(T_cam_world * (bundle.T_world_bundle * Eigen::Vector3d(cx[j], cy[j], 0.0)));
    ASSERT_TRUE(px.has_value());
    o.detection.corners[j] = *px + Eigen::Vector2d(noise(rng), noise(rng));
    o.normalized[j] = model.undistort(model.from_pixel(o.detection.corners[j]));
  }
  const std::vector<TagObservation> observations = {o};
  const PlanarTagPose planar = estimate_tag_pose(o, 0.16);
  const Pose start_a =
      body_pose_from_camera(bundle.T_world_bundle, planar.T_cam_tag, chain.cameras[0].T_cam_imu);
  const Pose start_b = body_pose_from_camera(bundle.T_world_bundle, planar.T_cam_tag_alternative,
                                             chain.cameras[0].T_cam_imu);
  JointTagSettings settings;
  const JointTagEstimate a =
      estimate_joint_tag_pose(observations, map, chain, start_a, {}, settings);
  const JointTagEstimate b =
      estimate_joint_tag_pose(observations, map, chain, start_b, {}, settings);
  ASSERT_TRUE(a.converged && b.converged);
  // The precondition: two distinct minima, metres apart at this distance.
  ASSERT_GT((a.T_world_body.p - b.T_world_body.p).norm(), 0.5);
  EXPECT_TRUE(std::isinf(a.ambiguity_ratio));
  EXPECT_TRUE(std::isinf(b.ambiguity_ratio));
  const JointTagEstimate& lower = a.cost < b.cost ? a : b;
  const double ratio = std::max(a.cost, b.cost) / std::min(a.cost, b.cost);
  for (const bool a_first : {true, false}) {
    const JointTagEstimate both =
        estimate_joint_tag_pose(observations, map, chain, a_first ? start_a : start_b,
                                {a_first ? start_b : start_a}, settings);
    ASSERT_TRUE(both.converged);
    EXPECT_LT((both.T_world_body.p - lower.T_world_body.p).norm(), 1e-3) << "a first: " << a_first;
    EXPECT_NEAR(both.cost, lower.cost, 1e-6 * lower.cost);
    EXPECT_NEAR(both.ambiguity_ratio, ratio, 1e-3 * ratio);
  }
}

// The corner factor comes from the registry by name (`atm.corner_factor`):
// bundle_tag, or a type that takes its place (one pose, the same
// measurement); anything else fails naming the line.
TEST(JointTagEstimator, TheCornerFactorIsARegisteredTypeThatFits) {
  const auto registries = make_registries();
  const auto type_of = [&](const std::string& name) {
    return corner_factor_type(
        *registries, ConfigNode::parse("corner_factor: " + name, "atm.yaml")["corner_factor"]);
  };
  EXPECT_EQ(type_of("bundle_tag")->measurement_size(), BundleTagMeasurement::kSize);
  EXPECT_NE(test::error_of([&] { type_of("bundle_tg"); }).find("did you mean 'bundle_tag'"),
            std::string::npos);
  EXPECT_EQ(test::error_of([&] { type_of("absolute_pose"); }),
            "atm.yaml:1: corner_factor: factor type 'absolute_pose' cannot be a tag corner's "
            "factor: it must tie one pose, take the 21-value bundle_tag measurement and give a "
            "pixel residual (2)");
}

}  // namespace
}  // namespace fmc
