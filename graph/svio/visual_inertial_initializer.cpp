#include "graph/svio/visual_inertial_initializer.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "frontends/pnp.hpp"
#include "frontends/stationary_initializer.hpp"
#include "graph/svio/gyro_bias_alignment.hpp"

namespace fmc {

DynamicInitSettings read_dynamic_init_settings(const ConfigNode& n) {
  n.expect_keys(
      {"span_s", "keyframe_interval_s", "min_inliers", "pnp_threshold_px", "gravity_tolerance"});
  DynamicInitSettings s;
  for (auto [key, value] :
       {std::pair{"span_s", &s.span_s}, std::pair{"keyframe_interval_s", &s.keyframe_interval_s},
        std::pair{"pnp_threshold_px", &s.pnp_threshold_px},
        std::pair{"gravity_tolerance", &s.gravity_tolerance}}) {
    *value = n.get_or(key, *value);
    if (!(*value > 0.0)) n[key].fail("must be positive");
  }
  // Three keyframes at least: 6 (n - 1) equations for 3 n + 3 unknowns.
  if (s.span_s < 2.0 * s.keyframe_interval_s)
    n["span_s"].fail("must hold three keyframes (2 x keyframe_interval_s)");
  s.min_inliers = n.get_or("min_inliers", s.min_inliers);
  if (s.min_inliers < 6) n["min_inliers"].fail("must be at least 6 (PnP)");
  return s;
}

std::string describe(const DynamicInit& init) {
  char buffer[320];
  std::snprintf(buffer, sizeof buffer,
                "started dynamic (%d keyframes over %.2f s, PnP inliers >= %d, |g| solved %.3f "
                "m/s^2); speed %.3f m/s (sigma %.3f), gravity direction sigma %.2f deg, gyro bias "
                "(%.4f, %.4f, %.4f) rad/s",
                init.keyframes, init.span_s, init.min_inliers, init.gravity_solved,
                init.v_IR.norm(), init.velocity_sigma_mps,
                init.gravity_direction_sigma_rad * 180.0 / M_PI, init.gyro_bias.x(),
                init.gyro_bias.y(), init.gyro_bias.z());
  return buffer;
}

VisualInertialInitializer::VisualInertialInitializer(DynamicInitSettings settings,
                                                     const StereoRig& rig,
                                                     const StereoTriangulationLimits& limits,
                                                     const ImuNoiseParameters& noise,
                                                     unsigned long long seed)
    : settings_(settings),
      rig_(rig),
      T_right_left_(rig.T_right_imu * rig.T_left_imu.inverse()),
      limits_(limits),
      noise_(noise),
      seed_(seed) {}

void VisualInertialInitializer::add_imu(const ImuSample& sample) {
  imu_.push_back(sample);
  // Kept: from the sample before the oldest keyframe on (or span_s back).
  const TimeNs keep_from = keyframes_.empty()
                               ? sample.t - static_cast<TimeNs>(settings_.span_s * 1e9)
                               : keyframes_.front().t;
  while (imu_.size() > 2 && imu_[1].t <= keep_from) imu_.pop_front();
}

ImuPreintegrator VisualInertialInitializer::preintegrate(TimeNs from, TimeNs to,
                                                         const Eigen::Vector3d& gyro_bias) const {
  ImuPreintegrator p(noise_, Eigen::Vector3d::Zero(), gyro_bias);
  const auto at = [&](TimeNs t) {
    const auto after = std::lower_bound(imu_.begin(), imu_.end(), t,
                                        [](const ImuSample& s, TimeNs v) { return s.t < v; });
    if (after == imu_.end()) return imu_.back();
    if (after->t == t || after == imu_.begin()) return *after;
    return interpolate(*std::prev(after), *after, t);
  };
  p.add(at(from));
  for (const ImuSample& s : imu_)
    if (s.t > from && s.t < to) p.add(s);
  p.add(at(to));
  return p;
}

std::optional<DynamicInit> VisualInertialInitializer::add_frame(TimeNs t,
                                                                const FrameFeatures& features,
                                                                bool attempt) {
  const TimeNs interval = static_cast<TimeNs>(settings_.keyframe_interval_s * 1e9);
  if (!keyframes_.empty() && t - keyframes_.back().t < interval * 0.999) return std::nullopt;
  if (imu_.empty() || imu_.front().t > t || imu_.back().t < t) return std::nullopt;
  Keyframe k;
  k.t = t;
  for (const TrackedFeature& f : features.features)
    if (f.left_normalized) k.observations[f.id] = {*f.left_normalized, f.right_normalized};
  keyframes_.push_back(std::move(k));
  const TimeNs span = static_cast<TimeNs>(settings_.span_s * 1e9);
  while (keyframes_.size() > 1 && t - keyframes_[1].t >= span) keyframes_.pop_front();
  if (!attempt || t - keyframes_.front().t < span * 0.999 || keyframes_.front().t < imu_.front().t)
    return std::nullopt;
  return solve();
}

std::optional<DynamicInit> VisualInertialInitializer::solve() {
  const std::size_t n = keyframes_.size();
  // Structure at true scale in C0 (the first keyframe's left camera); each
  // keyframe's pose by PnP, its own stereo points added through that pose.
  std::map<long, Eigen::Vector3d> p_c0;
  std::vector<Pose> T_c0_imu;
  int min_inliers = 1 << 30;
  for (std::size_t k = 0; k < n; ++k) {
    Pose T_ck_c0;
    if (k > 0) {
      std::vector<Eigen::Vector3d> points;
      std::vector<Eigen::Vector2d> normalized;
      for (const auto& [id, z] : keyframes_[k].observations) {
        const auto it = p_c0.find(id);
        if (it == p_c0.end()) continue;
        points.push_back(it->second);
        normalized.push_back(z.first);
      }
      const auto pnp = solve_pnp_ransac(points, normalized,
                                        settings_.pnp_threshold_px / rig_.left_focal_px, seed_ + k);
      const int inliers = pnp ? static_cast<int>(pnp->inliers.size()) : 0;
      if (inliers < settings_.min_inliers) {
        why_not_ = "keyframe " + std::to_string(k) + " of " + std::to_string(n) + ": " +
                   std::to_string(inliers) + " PnP inliers of " + std::to_string(points.size());
        return std::nullopt;
      }
      min_inliers = std::min(min_inliers, inliers);
      T_ck_c0 = pnp->T_cam_world;
    }
    const Pose T_c0_ck = T_ck_c0.inverse();
    for (const auto& [id, z] : keyframes_[k].observations) {
      if (!z.second || p_c0.count(id)) continue;
      if (const auto p = triangulate_stereo(z.first, *z.second, T_right_left_, limits_))
        p_c0.emplace(id, T_c0_ck * *p);
    }
    T_c0_imu.push_back(T_c0_ck * rig_.T_left_imu);
  }
  // 1. Gyroscope bias (Eq. 10).
  std::vector<ImuPreintegrator> pre;
  std::vector<Eigen::Quaterniond> q_vision;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    pre.push_back(preintegrate(keyframes_[k].t, keyframes_[k + 1].t, Eigen::Vector3d::Zero()));
    q_vision.push_back(T_c0_imu[k].q.conjugate() * T_c0_imu[k + 1].q);
  }
  const GyroBiasAlignment gyro = align_gyro_bias(&pre, q_vision);
  const Eigen::Vector3d gyro_bias = gyro.observable ? gyro.gyro_bias : Eigen::Vector3d::Zero();
  if (!gyro.observable)
    for (auto& p : pre) p.repropagate(Eigen::Vector3d::Zero(), gyro_bias);
  // 2. Velocities and gravity in C0: x = (v_0 .. v_n-1, g).
  const int unknowns = static_cast<int>(3 * n + 3), rows = static_cast<int>(6 * (n - 1));
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, unknowns);
  Eigen::VectorXd b(rows);
  const int g_col = static_cast<int>(3 * n);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const int r = static_cast<int>(6 * k), v_k = static_cast<int>(3 * k);
    const double dt = pre[k].dt();
    const Eigen::Matrix3d R_k = T_c0_imu[k].q.toRotationMatrix();
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    A.block<3, 3>(r, v_k) = dt * I;
    A.block<3, 3>(r, g_col) = 0.5 * dt * dt * I;
    b.segment<3>(r) = T_c0_imu[k + 1].p - T_c0_imu[k].p - R_k * pre[k].delta_p();
    A.block<3, 3>(r + 3, v_k) = -I;
    A.block<3, 3>(r + 3, v_k + 3) = I;
    A.block<3, 3>(r + 3, g_col) = -dt * I;
    b.segment<3>(r + 3) = R_k * pre[k].delta_v();
  }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  const double sigma2 = (A * x - b).squaredNorm() / std::max(1, rows - unknowns);
  const Eigen::Vector3d g_solved = x.segment<3>(g_col);
  const Eigen::MatrixXd cov = sigma2 * (A.transpose() * A).inverse();
  DynamicInit out;
  out.gravity_solved = g_solved.norm();
  if (std::abs(out.gravity_solved - noise_.gravity) > settings_.gravity_tolerance) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "gravity solved at %.3f m/s^2", out.gravity_solved);
    why_not_ = buffer;
    return std::nullopt;
  }
  const Eigen::Vector3d g_hat = g_solved.normalized();
  const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - g_hat * g_hat.transpose();
  out.gravity_direction_sigma_rad =
      std::sqrt((across * cov.block<3, 3>(g_col, g_col) * across).trace() / 2.0) /
      out.gravity_solved;
  // |g| fixed: the velocities again, with g known.
  const Eigen::Vector3d g = noise_.gravity * g_hat;
  const Eigen::MatrixXd A_v = A.leftCols(g_col);
  const Eigen::VectorXd v = A_v.colPivHouseholderQr().solve(b - A.rightCols<3>() * g);
  const double sigma2_v =
      (A_v * v - (b - A.rightCols<3>() * g)).squaredNorm() / std::max(1, rows - g_col);
  const Eigen::Matrix3d cov_v =
      (sigma2_v * (A_v.transpose() * A_v).inverse()).bottomRightCorner<3, 3>();
  out.velocity_sigma_mps = std::sqrt(cov_v.trace() / 3.0);
  // The start state at the last keyframe, in IR.
  const Pose& T_c0_imu_last = T_c0_imu.back();
  const Eigen::Vector3d up_in_imu = T_c0_imu_last.q.conjugate() * (-g_hat);
  out.q_IR_imu = ir_attitude_from_up(up_in_imu);
  out.v_IR = out.q_IR_imu * (T_c0_imu_last.q.conjugate() * v.tail<3>());
  out.gyro_bias = gyro_bias;
  out.gyro_bias_observable = gyro.observable;
  out.t = keyframes_.back().t;
  out.keyframes = static_cast<int>(n);
  out.min_inliers = min_inliers;
  out.span_s = ns_to_seconds(keyframes_.back().t - keyframes_.front().t);
  why_not_.clear();
  return out;
}

}  // namespace fmc
