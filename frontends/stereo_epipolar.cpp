#include "frontends/stereo_epipolar.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace fmc {

std::optional<EpipolarMatch> snap_to_epipolar_curve(
    const CameraModel& left, const CameraModel& right, const Pose& T_right_left,
    const Eigen::Vector2d& left_px, const Eigen::Vector2d& right_px, const Eigen::Matrix2d& G,
    double min_inverse_depth) {
  const Eigen::Vector3d ray_left = left.ray(left_px);
  const Eigen::Vector3d bearing = ray_left / ray_left.z();  // z = 1: rho is 1 / z_left
  // A left point at depth z is T_right_left * (bearing z) = z (R bearing + rho t):
  // the right pixel depends on rho = 1 / z alone.
  const Eigen::Vector3d direction = T_right_left.q * bearing;
  const Eigen::Vector3d& t = T_right_left.p;
  const auto curve = [&](double rho) { return right.project(direction + rho * t); };
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(G);
  const double strongest = eigen.eigenvalues()[1];
  if (!(strongest > 0.0)) return std::nullopt;
  // The metric's shape only matters; a small isotropic part keeps an edge's
  // solve finite.
  const Eigen::Matrix2d W = G / strongest + 1e-3 * Eigen::Matrix2d::Identity();
  double rho = 0.0;
  Eigen::Vector2d J = Eigen::Vector2d::Zero();
  std::optional<Eigen::Vector2d> at;
  for (int iteration = 0; iteration < 8; ++iteration) {
    // Gauss-Newton on the scalar rho; the curve is nearly linear in it
    // (disparity ~ f b rho), distortion bends it slightly.
    constexpr double h = 1e-5;
    at = curve(rho);
    const auto ahead = curve(rho + h), behind = curve(rho - h);
    if (!at || !ahead || !behind) return std::nullopt;
    J = (*ahead - *behind) / (2.0 * h);
    const double JWJ = J.dot(W * J);
    if (!(JWJ > 0.0)) return std::nullopt;
    const double step = -J.dot(W * (*at - right_px)) / JWJ;
    rho += step;
    if (std::abs(step) < 1e-9) break;
  }
  at = curve(rho);
  if (!at || rho < min_inverse_depth) return std::nullopt;
  EpipolarMatch m;
  m.right_px = *at;
  m.inverse_depth = rho;
  const Eigen::Vector2d u = J.normalized();
  m.information_ratio = u.dot(G * u) / strongest;
  m.moved_px = (*at - right_px).norm();
  return m;
}

}  // namespace fmc
