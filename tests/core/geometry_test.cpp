#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <random>

#include "core/calibration.hpp"
#include "core/pose.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"

namespace fmc {
namespace {

Eigen::Vector3d random_vector(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> n(0.0, scale);
  return Eigen::Vector3d(n(rng), n(rng), n(rng));
}

TEST(So3, ExpMatchesAngleAxisAndLogInvertsIt) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d w = random_vector(rng, 1.0);
    if (w.norm() > 3.0) w *= 3.0 / w.norm();  // log returns angles in [0, pi]
    const Eigen::Quaterniond q = exp_so3(w);
    const Eigen::Quaterniond expected(Eigen::AngleAxisd(w.norm(), w.normalized()));
    EXPECT_LT(q.angularDistance(expected), 1e-12);
    EXPECT_LT((log_so3(q) - w).norm(), 1e-12);
  }
}

TEST(So3, SmallAnglesAreExact) {
  const Eigen::Vector3d w(1e-10, -2e-10, 3e-10);
  EXPECT_LT((log_so3(exp_so3(w)) - w).norm(), 1e-22);
  EXPECT_NEAR(exp_so3(w).norm(), 1.0, 1e-15);
}

TEST(So3, LogTakesTheShorterRotation) {
  const Eigen::Vector3d w(0.0, 0.0, 1.0);
  Eigen::Quaterniond q = exp_so3(w);
  q.coeffs() = -q.coeffs();  // same rotation, other hemisphere
  EXPECT_LT((log_so3(q) - w).norm(), 1e-12);
}

TEST(So3, SlerpEndpointsAndMidpoint) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond a = exp_so3(random_vector(rng, 1.0)),
                             b = exp_so3(random_vector(rng, 1.0));
    EXPECT_LT(slerp(a, b, 0.0).angularDistance(a), 1e-9);
    EXPECT_LT(slerp(a, b, 1.0).angularDistance(b), 1e-9);
    const Eigen::Quaterniond mid = slerp(a, b, 0.5);
    EXPECT_NEAR(mid.angularDistance(a), mid.angularDistance(b), 1e-9);
    EXPECT_NEAR(mid.angularDistance(a), 0.5 * a.angularDistance(b), 1e-9);
    // Agrees with Eigen's own slerp.
    EXPECT_LT(mid.angularDistance(a.slerp(0.5, b)), 1e-9);
  }
}

TEST(So3, BoxplusInvertsBoxminus) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond a = exp_so3(random_vector(rng, 1.0)),
                             b = exp_so3(random_vector(rng, 1.0));
    EXPECT_LT(boxplus(b, boxminus(a, b)).angularDistance(a), 1e-12);
  }
}

TEST(So3, AverageOfQuaternionsIgnoresSignsAndWeights) {
  const Eigen::Quaterniond base = exp_so3(Eigen::Vector3d(0.3, -0.2, 1.0));
  Eigen::Quaterniond qs[3] = {base * exp_so3(Eigen::Vector3d(0.01, 0, 0)),
                              base * exp_so3(Eigen::Vector3d(-0.01, 0, 0)), base};
  qs[1].coeffs() = -qs[1].coeffs();
  const double w[3] = {1.0, 1.0, 2.0};
  EXPECT_LT(average_quaternions(qs, w, 3).angularDistance(base), 1e-6);
}

TEST(Pose, ComposeInverseAndAct) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < 50; ++i) {
    const Pose a(random_vector(rng, 3.0), exp_so3(random_vector(rng, 1.0)));
    const Pose b(random_vector(rng, 3.0), exp_so3(random_vector(rng, 1.0)));
    const Eigen::Vector3d x = random_vector(rng, 2.0);
    EXPECT_LT(((a * b) * x - a * (b * x)).norm(), 1e-12);
    EXPECT_LT((a.inverse() * (a * x) - x).norm(), 1e-12);
    EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-12);
    EXPECT_LT(boxminus(boxplus(b, boxminus(a, b)), a).norm(), 1e-12);
  }
}

TEST(Pose, InterpolationOfStampedPoses) {
  const Pose a(Eigen::Vector3d(0, 0, 0), Eigen::Quaterniond::Identity());
  const Pose b(Eigen::Vector3d(2, 4, 0), exp_so3(Eigen::Vector3d(0, 0, 1.0)));
  const Trajectory traj = {{1'000'000'000, a}, {2'000'000'000, b}};
  Pose out;
  ASSERT_TRUE(interpolate_at(traj, 1'250'000'000, &out));
  EXPECT_LT((out.p - Eigen::Vector3d(0.5, 1.0, 0)).norm(), 1e-12);
  EXPECT_LT(out.q.angularDistance(exp_so3(Eigen::Vector3d(0, 0, 0.25))), 1e-12);
  ASSERT_TRUE(interpolate_at(traj, 2'000'000'000, &out));
  EXPECT_LT((out.p - b.p).norm(), 1e-15);
  EXPECT_FALSE(interpolate_at(traj, 999'999'999, &out));
  EXPECT_FALSE(interpolate_at(traj, 2'000'000'001, &out));
}

TEST(PoseManifold, SatisfiesCeresManifoldInvariants) {
  using namespace ceres;  // the invariant macro names ceres helpers unqualified
  const PoseManifold manifold;
  std::mt19937_64 rng(5);
  for (int i = 0; i < 20; ++i) {
    Vector x(7), y(7), delta(6);
    pose_to_parameters(Pose(random_vector(rng, 3.0), exp_so3(random_vector(rng, 1.0))), x.data());
    pose_to_parameters(Pose(random_vector(rng, 3.0), exp_so3(random_vector(rng, 1.0))), y.data());
    delta << random_vector(rng, 1.0), random_vector(rng, 0.3);
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
  }
  EXPECT_EQ(manifold.AmbientSize(), kPoseParameterSize);
  EXPECT_EQ(manifold.TangentSize(), kPoseTangentSize);
}

TEST(PoseManifold, ParameterRoundTrip) {
  const Pose pose(Eigen::Vector3d(1, 2, 3), exp_so3(Eigen::Vector3d(0.1, 0.2, 0.3)));
  double x[7];
  pose_to_parameters(pose, x);
  EXPECT_DOUBLE_EQ(x[6], pose.q.w());  // Eigen storage: x, y, z, w
  const Pose back = pose_from_parameters(x);
  EXPECT_LT((back.p - pose.p).norm(), 1e-15);
  EXPECT_LT(back.q.angularDistance(pose.q), 1e-15);
}

}  // namespace
}  // namespace fmc

#include "core/camera_model.hpp"

namespace fmc {
namespace {

TEST(CameraModel, UndistortInvertsDistortForTheD455AndEquidistant) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  CameraCalibration fisheye = chain.cameras[0];
  fisheye.distortion = DistortionModel::kEquidistant;
  fisheye.distortion_coeffs = Eigen::Vector4d(-0.01, 0.02, -0.005, 0.001);
  for (const auto& calibration : {chain.cameras[0], chain.cameras[1], fisheye}) {
    const CameraModel camera(calibration);
    double worst = 0.0;
    for (int v = 0; v < camera.height(); v += 20) {
      for (int u = 0; u < camera.width(); u += 20) {
        const Eigen::Vector2d pixel(u, v);
        const Eigen::Vector3d ray = camera.ray(pixel);
        worst = std::max(worst, (*camera.project(3.0 * ray) - pixel).norm());
      }
    }
    EXPECT_LT(worst, 1e-9) << to_string(calibration.distortion);
  }
}

TEST(CameraModel, RadtanMatchesTheKalibrFormula) {
  CameraCalibration c;
  c.intrinsics = Eigen::Vector4d(400, 410, 320, 240);
  c.distortion = DistortionModel::kRadtan;
  c.distortion_coeffs = Eigen::Vector4d(0.1, -0.05, 0.001, -0.002);
  c.width = 640;
  c.height = 480;
  const CameraModel camera(c);
  const double x = 0.3, y = -0.2, r2 = x * x + y * y, radial = 1 + 0.1 * r2 - 0.05 * r2 * r2;
  const Eigen::Vector2d expected(x * radial + 2 * 0.001 * x * y + -0.002 * (r2 + 2 * x * x),
                                 y * radial + 0.001 * (r2 + 2 * y * y) + 2 * -0.002 * x * y);
  const Eigen::Vector2d pixel = *camera.project(Eigen::Vector3d(x, y, 1.0) * 2.0);
  EXPECT_LT((pixel - Eigen::Vector2d(400 * expected.x() + 320, 410 * expected.y() + 240)).norm(),
            1e-12);
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0, 0, -1)).has_value());
}

}  // namespace
}  // namespace fmc
