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
#include "factors/anchored_bundle_tag_factor.hpp"
#include "factors/bundle_tag_factor.hpp"
#include "factors/factor_record.hpp"
#include "factors/imu_preintegration.hpp"
#include "factors/marginalization_prior.hpp"
#include "factors/stereo_reprojection_factor.hpp"
#include "factors/tag_photometric_factor.hpp"
#include "tests/support/tag_pixels.hpp"

namespace fmc::test {

struct FactorSample {
  FactorRecord record;
  // The kinds of record.keys' states where the type's own list is empty (a
  // type of variable arity).
  std::vector<StateKind> kinds;
  std::vector<std::vector<double>> truth;  // one parameter block per key
  // Where the Jacobian test evaluates for a type whose Jacobian is exact at
  // one point only (the marginalisation prior's, at its linearisation point:
  // the first-estimate form of VINS-Mono and OKVIS); empty: near the truth.
  std::vector<std::vector<double>> jacobian_point;
  // Scales the perturbations of the Jacobian and pull-back tests, for a
  // factor that sees a small neighbourhood only (a photometric residual
  // reaches about a pixel footprint from its minimum).
  double perturbation_scale = 1.0;
  // The central differences' step (in each tangent direction).
  double jacobian_step = 1e-6;
  std::vector<bool> hold_constant;  // in the pull-back solve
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

// A D455-like camera with radial-tangential distortion.
inline CameraCalibration d455_like_camera() {
  CameraCalibration camera;
  camera.intrinsics = Eigen::Vector4d(430.0, 431.0, 424.0, 240.0);
  camera.distortion = DistortionModel::kRadtan;
  camera.distortion_coeffs = Eigen::Vector4d(-0.05, 0.04, 0.001, -0.0008);
  return camera;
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

// Moves a Euclidean block: a speed-bias [v, b_a, b_g] by ~0.3 m/s,
// ~0.05 m/s^2, ~0.01 rad/s; an inverse depth by ~10 %; a tag response
// [a, b] by ~0.3 DN.
inline void perturb_euclidean(std::vector<double>* block, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  if (block->size() == 1) {
    (*block)[0] *= 1.0 + 0.1 * n(rng);
    return;
  }
  for (std::size_t k = 0; k < block->size(); ++k)
    (*block)[k] += (k < 3 ? 0.3 : k < 6 ? 0.05 : 0.01) * n(rng);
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
    const CameraCalibration camera = d455_like_camera();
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
    s.record.measurement = BundleTagMeasurement::of(pixel, p_world, T_cam_body, camera).encode();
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
  makers["anchored_bundle_tag"] = [](std::mt19937_64& rng) {
    // bundle_tag's corner, seen from a pose in IR under a random world anchor.
    const CameraCalibration camera = d455_like_camera();
    const Pose T_IR_body = random_pose(rng);
    std::uniform_real_distribution<double> lateral(-1.0, 1.0), yaw(-3.0, 3.0);
    const std::array<double, 4> anchor{5.0 * lateral(rng), 5.0 * lateral(rng), lateral(rng),
                                       yaw(rng)};
    const Pose T_cam_body(Eigen::Vector3d(0.03, -0.01, 0.02),
                          exp_so3(Eigen::Vector3d(0.01, -0.02, 0.015)));
    const Eigen::Vector3d p_cam(lateral(rng), 0.5 * lateral(rng), 4.0);
    const Eigen::Vector3d p_world =
        anchor_pose(anchor) * (T_IR_body * (T_cam_body.inverse() * p_cam));
    const CameraModel model(camera);
    const Eigen::Vector2d pixel = *model.project(p_cam);
    FactorSample s;
    s.record.type = "anchored_bundle_tag";
    s.record.keys = {0, 1};
    s.record.measurement = BundleTagMeasurement::of(pixel, p_world, T_cam_body, camera).encode();
    s.record.sqrt_information = random_sqrt_information(rng, 2);
    s.truth = {pose_block(T_IR_body), {anchor.begin(), anchor.end()}};
    s.hold_constant = {false, false};
    // Only the corner's pixel is observable (2 of 10 dof).
    s.error = [=](const std::vector<std::vector<double>>& e) {
      const Pose T_world_body =
          anchor_pose({e[1][0], e[1][1], e[1][2], e[1][3]}) * pose_from_parameters(e[0].data());
      const auto seen = model.project(T_cam_body * (T_world_body.inverse() * p_world));
      return seen ? (*seen - pixel).norm() : 1e9;
    };
    return s;
  };
  makers["imu_preintegration"] = [](std::mt19937_64& rng) {
    // 0.3 s of random smooth IMU readings at 200 Hz, preintegrated at the
    // true biases; state j follows from state i and the preintegration.
    std::normal_distribution<double> n(0.0, 1.0);
    ImuNoiseParameters noise;
    noise.accel_noise_density = 0.0028;
    noise.gyro_noise_density = 0.00016;
    noise.accel_random_walk = 0.00086;
    noise.gyro_random_walk = 0.000022;
    const Eigen::Vector3d ba(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng));
    const Eigen::Vector3d bg(0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng));
    ImuPreintegrator pre(noise, ba, bg);
    const Eigen::Vector3d w0(n(rng), n(rng), n(rng)), a0(n(rng), n(rng), 9.81 + n(rng));
    for (int k = 0; k <= 60; ++k) {
      const double t = 0.005 * k;
      ImuSample s;
      s.t = static_cast<TimeNs>(k) * 5'000'000;
      s.gyro = w0 * std::cos(3.0 * t) + Eigen::Vector3d(0.2, -0.1, 0.3) * t;
      s.accel = a0 + Eigen::Vector3d(std::sin(5.0 * t), std::cos(4.0 * t), 0.5 * t);
      pre.add(s);
    }
    const Pose T_i = random_pose(rng);
    const Eigen::Vector3d v_i(n(rng), n(rng), n(rng));
    const Eigen::Vector3d g(0.0, 0.0, noise.gravity);
    const double dt = pre.dt();
    const Pose T_j(T_i.p + v_i * dt - 0.5 * g * dt * dt + T_i.q * pre.delta_p(),
                   T_i.q * pre.delta_q());
    const Eigen::Vector3d v_j = v_i - g * dt + T_i.q * pre.delta_v();
    const auto speed_bias = [&](const Eigen::Vector3d& v) {
      return std::vector<double>{v.x(),  v.y(),  v.z(),  ba.x(), ba.y(),
                                 ba.z(), bg.x(), bg.y(), bg.z()};
    };
    FactorSample s;
    s.record.type = "imu_preintegration";
    s.record.keys = {0, 1, 2, 3};
    s.record.measurement = ImuPreintegrationMeasurement::of(pre).encode();
    s.record.sqrt_information = imu_preintegration_sqrt_information(pre);
    s.truth = {pose_block(T_i), speed_bias(v_i), pose_block(T_j), speed_bias(v_j)};
    s.hold_constant = {true, true, false, false};  // state i fixes the gauge
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      double d = pose_distance(e[2], truth[2]);
      for (int k = 0; k < 9; ++k) d += std::abs(e[3][k] - truth[3][k]);
      return d;
    };
    return s;
  };
  // A landmark 3-8 m in front of the anchor's left camera, seen from a second
  // keyframe ~0.5 m away (stereo_reprojection) or by the anchor's right camera.
  const auto landmark_sample = [](std::mt19937_64& rng, bool same_keyframe) {
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> u(-0.4, 0.4), depth(3.0, 8.0);
    const Pose T_left_imu(Eigen::Vector3d(0.01, -0.005, 0.02),
                          exp_so3(Eigen::Vector3d(0.01, 0.0, -0.01)));
    const Pose T_right_imu(Eigen::Vector3d(-0.085, -0.004, 0.021),
                           exp_so3(Eigen::Vector3d(0.0, 0.005, 0.0)));
    const Pose T_i = random_pose(rng);
    const Pose T_j =
        same_keyframe
            ? T_i
            : T_i * Pose(Eigen::Vector3d(0.3 * n(rng), 0.3 * n(rng), 0.3 * n(rng)),
                         exp_so3(Eigen::Vector3d(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng))));
    const Eigen::Vector2d bearing(u(rng), u(rng));
    const double d = depth(rng);
    const Eigen::Vector3d p_world = T_i * (T_left_imu.inverse() * (d * bearing.homogeneous()));
    const Pose& T_cam_imu = same_keyframe ? T_right_imu : (n(rng) > 0.0 ? T_left_imu : T_right_imu);
    const Eigen::Vector3d p_cam = T_cam_imu * (T_j.inverse() * p_world);
    const Eigen::Vector2d observed = p_cam.head<2>() / p_cam.z();
    FactorSample s;
    s.record.type = same_keyframe ? "stereo_depth" : "stereo_reprojection";
    s.record.keys = same_keyframe ? std::vector<StateKey>{2} : std::vector<StateKey>{0, 1, 2};
    s.record.measurement =
        StereoReprojectionMeasurement{bearing, observed, T_left_imu, T_cam_imu}.encode();
    s.record.sqrt_information = {430.0 / 1.5, 0.0, 0.0, 430.0 / 1.5};
    if (same_keyframe) {
      s.truth = {{1.0 / d}};
      s.hold_constant = {false};
      s.error = [d](const std::vector<std::vector<double>>& e) {
        return std::abs(e[0][0] - 1.0 / d) * d * d;
      };
    } else {
      s.truth = {pose_block(T_i), pose_block(T_j), {1.0 / d}};
      s.hold_constant = {true, false, true};
      // Only the observation's 2 dof are observable: the error in pixels.
      s.error = [=](const std::vector<std::vector<double>>& e) {
        const Eigen::Vector3d p =
            T_cam_imu * (pose_from_parameters(e[1].data()).inverse() * p_world);
        return 430.0 * (p.head<2>() / p.z() - observed).norm();
      };
    }
    return s;
  };
  makers["stereo_reprojection"] = [=](std::mt19937_64& rng) { return landmark_sample(rng, false); };
  makers["stereo_depth"] = [=](std::mt19937_64& rng) { return landmark_sample(rng, true); };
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
  makers["baro_altitude"] = [](std::mt19937_64& rng) {
    const Pose a = random_pose(rng);
    // A barometer's zero is metres off the take-off's height (the weather's
    // pressure); perturb_euclidean moves a 1-value state by ~10 % of it.
    std::uniform_real_distribution<double> offset(5.0, 10.0);
    const double b = offset(rng);
    FactorSample s;
    s.record.type = "baro_altitude";
    s.record.keys = {0, 1};
    s.record.measurement = {a.p.z() + b};
    s.record.sqrt_information = random_sqrt_information(rng, 1);
    s.truth = {pose_block(a), {b}};
    // One residual: the offset is observable with the pose held.
    s.hold_constant = {true, false};
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      return std::abs(e[1][0] - truth[1][0]);
    };
    return s;
  };
  makers["tag_photometric_patch"] = [](std::mt19937_64& rng) {
    // A 16 cm tag of random inner cells 1.5 m before the camera, 25 deg off
    // its normal, seen by a 72 px focal length camera (~150 pixels of
    // ~2 cm footprint, a cell's size), each with the brightness the model
    // predicts at the truth.
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    TagPhotometricPatchMeasurement m;
    m.pattern.cells = 10;
    m.pattern.white.assign(100, 1);
    for (int r = 1; r < 9; ++r)
      for (int c = 1; c < 9; ++c)
        m.pattern.white[static_cast<std::size_t>(r * 10 + c)] =
            (r == 1 || r == 8 || c == 1 || c == 8) ? 0 : (u(rng) > 0.0);
    m.tag_size_m = 0.16;
    m.T_world_tag = random_pose(rng);
    m.T_cam_body = Pose({0.05, -0.01, 0.02}, exp_so3(Eigen::Vector3d(0.05, 0.0, 0.0)));
    m.sigma_dn = 2.0;
    m.huber_threshold = 4.0;
    const Eigen::Matrix3d R_tag_cam =
        (Eigen::AngleAxisd(0.44 + 0.1 * u(rng), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Pose T_tag_cam(R_tag_cam * Eigen::Vector3d(0.01, -0.02, -1.5),
                         Eigen::Quaterniond(R_tag_cam));
    const Pose T_world_body = m.T_world_tag * T_tag_cam * m.T_cam_body;
    const std::vector<double> response = {20.0 + 5.0 * u(rng), 180.0 + 10.0 * u(rng)};
    m.samples = rendered_tag_pixels(T_tag_cam, m.pattern, m.tag_size_m, response[0], response[1],
                                    6.0 / 430.0);
    FactorSample s;
    s.record.type = "tag_photometric_patch";
    s.record.keys = {0, 1};
    s.record.measurement = m.encode();
    s.record.sqrt_information = {0.5 + std::uniform_real_distribution<double>(0.0, 1.5)(rng)};
    s.truth = {pose_block(T_world_body), response};
    s.hold_constant = {false, false};
    // Perturbations of 1 % of the defaults: about 5 mm and 0.17 deg (5 mm at
    // the tag), within a quarter of a pixel footprint, the basin of the
    // box-filtered edges (at 2 % some starts leave it; the refiner starts at
    // the corner solution, a few millimetres off).
    s.perturbation_scale = 0.01;
    // The model is piecewise bilinear: a difference whose step carries a box
    // edge across a cell edge is off. A step of 1e-9 moves a hit point by
    // ~2e-9 m, so of ~150 pixels x 4 box edges x 6 directions one straddles a
    // 20 mm cell's edge with odds ~1e-4 per trial; rounding O(eps |r| / h)
    // ~1e-5 stays far below the tolerance (1e-6 of entries ~1e4).
    s.jacobian_step = 1e-9;
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      return pose_distance(e[0], truth[0]) +
             1e-3 * (std::abs(e[1][0] - truth[1][0]) + std::abs(e[1][1] - truth[1][1]));
    };
    return s;
  };
  makers["marginalization_prior"] = [](std::mt19937_64& rng) {
    // A full-rank prior on a pose and a speed-bias, linearised away from the
    // truth, whose residual r0 + J (x [-] x0) vanishes at the truth.
    std::normal_distribution<double> n(0.0, 1.0);
    FactorSample s;
    s.kinds = {StateKind::kPose, StateKind::kSpeedBias};
    const Pose a = random_pose(rng);
    std::vector<double> speed_bias(9);
    for (double& v : speed_bias) v = n(rng);
    s.truth = {pose_block(a), speed_bias};
    MarginalizationPriorMeasurement m;
    Vector6d delta;
    for (int i = 0; i < 6; ++i) delta[i] = 0.2 * n(rng);
    m.linearization_points = {pose_block(boxplus(a, delta)), speed_bias};
    for (double& v : m.linearization_points[1]) v += 0.2 * n(rng);
    const int rows = 15;
    m.jacobian = Eigen::MatrixXd::Identity(rows, 15);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < 15; ++c) m.jacobian(r, c) += 0.3 * n(rng);
    Eigen::VectorXd dx(15);
    StateKind::kPose.manifold->Minus(s.truth[0].data(), m.linearization_points[0].data(),
                                     dx.data());
    for (int i = 0; i < 9; ++i) dx[6 + i] = s.truth[1][i] - m.linearization_points[1][i];
    m.residual = -m.jacobian * dx;
    s.jacobian_point = m.linearization_points;
    s.record.type = "marginalization_prior";
    s.record.keys = {0, 1};
    s.record.measurement = m.encode();
    s.record.sqrt_information = {0.5 + std::uniform_real_distribution<double>(0.0, 1.5)(rng)};
    s.hold_constant = {false, false};
    s.error = [truth = s.truth](const std::vector<std::vector<double>>& e) {
      double d = pose_distance(e[0], truth[0]);
      for (int i = 0; i < 9; ++i) d += std::abs(e[1][i] - truth[1][i]);
      return d;
    };
    return s;
  };
  return makers;
}

}  // namespace fmc::test
