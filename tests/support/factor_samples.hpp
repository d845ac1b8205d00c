// One sample generator per registered factor type: true states, a record
// whose measurement is exact at the truth (with a random, non-trivial
// sqrt-information), which states a pull-back solve holds constant, and the
// error of the observable part against the truth. The generic factor tests
// require a sample for every registered type, so a factor cannot be added
// without its tests.
#pragma once

#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "factors/bundle_tag_factor.hpp"
#include "factors/factor_record.hpp"

namespace fmc::test {

struct FactorSample {
  FactorRecord record;
  std::vector<std::vector<double>> truth;  // one parameter block per key
  std::vector<bool> hold_constant;         // in the pull-back solve
  // Distance of the observable part of `estimate` from the truth.
  std::function<double(const std::vector<std::vector<double>>&)> error;
};

using SampleMaker = std::function<FactorSample(std::mt19937_64&)>;

inline Pose random_pose(std::mt19937_64& rng, double extent = 5.0) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d p(extent * n(rng), extent * n(rng), extent * n(rng));
  const Eigen::Vector3d w(n(rng), n(rng), n(rng));
  return Pose(p, exp_so3(w));
}

inline std::vector<double> pose_block(const Pose& pose) {
  std::vector<double> v(kPoseParameterSize);
  pose_to_parameters(pose, v.data());
  return v;
}

// Random upper-triangular S with a well-conditioned positive diagonal.
inline std::vector<double> random_sqrt_information(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> diag(0.5, 3.0), off(-0.3, 0.3);
  std::vector<double> s(static_cast<std::size_t>(n * n), 0.0);
  for (int r = 0; r < n; ++r) {
    for (int c = r; c < n; ++c)
      s[static_cast<std::size_t>(r * n + c)] = r == c ? diag(rng) : off(rng);
  }
  return s;
}

inline double pose_distance(const std::vector<double>& a, const std::vector<double>& b) {
  const Vector6d d = boxminus(pose_from_parameters(a.data()), pose_from_parameters(b.data()));
  return d.norm();
}

inline std::map<std::string, SampleMaker> factor_sample_makers() {
  std::map<std::string, SampleMaker> makers;
  makers["relative_pose"] = [](std::mt19937_64& rng) {
    const Pose a = random_pose(rng), b = random_pose(rng);
    FactorSample s;
    s.record.type = "relative_pose";
    s.record.keys = {0, 1};
    s.record.measurement = pose_block(a.inverse() * b);
    s.record.sqrt_information = random_sqrt_information(rng, 6);
    s.record.weight = 0.7;
    s.truth = {pose_block(a), pose_block(b)};
    s.hold_constant = {true, false};  // the gauge: one pose fixed
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      return pose_distance(e[1], truth[1]);
    };
    return s;
  };
  makers["absolute_pose"] = [](std::mt19937_64& rng) {
    const Pose a = random_pose(rng);
    FactorSample s;
    s.record.type = "absolute_pose";
    s.record.keys = {0};
    s.record.measurement = pose_block(a);
    s.record.sqrt_information = random_sqrt_information(rng, 6);
    s.truth = {pose_block(a)};
    s.hold_constant = {false};
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      return pose_distance(e[0], truth[0]);
    };
    return s;
  };
  makers["bundle_tag"] = [](std::mt19937_64& rng) {
    // A D455-like camera 4 m from a corner; the body pose is random.
    CameraCalibration camera;
    camera.intrinsics = Eigen::Vector4d(430.0, 431.0, 424.0, 240.0);
    camera.distortion = DistortionModel::kRadtan;
    camera.distortion_coeffs = Eigen::Vector4d(-0.05, 0.04, 0.001, -0.0008);
    const Pose T_world_body = random_pose(rng);
    const Pose T_cam_body(Eigen::Vector3d(0.03, -0.01, 0.02),
                          exp_so3(Eigen::Vector3d(0.01, -0.02, 0.015)));
    std::uniform_real_distribution<double> lateral(-1.0, 1.0);
    const Eigen::Vector3d p_cam(lateral(rng), 0.5 * lateral(rng), 4.0);
    const Eigen::Vector3d p_world = T_world_body * (T_cam_body.inverse() * p_cam);
    const CameraModel model(camera);
    const Eigen::Vector2d pixel = *model.project(p_cam);
    FactorSample s;
    s.record.type = "bundle_tag";
    s.record.keys = {0};
    s.record.measurement = bundle_tag_measurement(pixel, p_world, T_cam_body, camera);
    s.record.sqrt_information = random_sqrt_information(rng, 2);
    s.truth = {pose_block(T_world_body)};
    s.hold_constant = {false};
    // Only the corner's pixel is observable (2 of 6 dof).
    s.error = [=](const std::vector<std::vector<double>>& e) {
      const Pose T = pose_from_parameters(e[0].data());
      const auto seen = model.project(T_cam_body * (T.inverse() * p_world));
      return seen ? (*seen - pixel).norm() : 1e9;
    };
    return s;
  };
  makers["altitude"] = [](std::mt19937_64& rng) {
    const Pose a = random_pose(rng);
    FactorSample s;
    s.record.type = "altitude";
    s.record.keys = {0};
    s.record.measurement = {a.p.z()};
    s.record.sqrt_information = random_sqrt_information(rng, 1);
    s.truth = {pose_block(a)};
    s.hold_constant = {false};
    // Only the height is observable.
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      return std::abs(e[0][2] - truth[0][2]);
    };
    return s;
  };
  return makers;
}

}  // namespace fmc::test
