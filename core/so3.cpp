#include "core/so3.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace fmc {

Eigen::Matrix3d hat(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return m;
}

Eigen::Quaterniond exp_so3(const Eigen::Vector3d& omega) {
  const double angle = omega.norm();
  const double half = 0.5 * angle;
  // sin(half)/angle, with its Taylor series near zero.
  const double k = angle < 1e-8 ? 0.5 - angle * angle / 48.0 : std::sin(half) / angle;
  const Eigen::Vector3d v = k * omega;
  return Eigen::Quaterniond(std::cos(half), v.x(), v.y(), v.z());
}

Eigen::Vector3d log_so3(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shorter rotation, angle <= pi
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  if (sin_half < 1e-8) {
    // angle ~ 2 * sin_half; first-order series of 2 atan2(s, w) / s.
    return (2.0 / q.w()) * v;
  }
  const double angle = 2.0 * std::atan2(sin_half, q.w());
  return (angle / sin_half) * v;
}

Eigen::Quaterniond slerp(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1, double t) {
  Eigen::Quaterniond target = q1;
  if (q0.dot(q1) < 0.0) target.coeffs() = -target.coeffs();
  const Eigen::Vector3d delta = log_so3(q0.conjugate() * target);
  return (q0 * exp_so3(t * delta)).normalized();
}

Eigen::Vector3d boxminus(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return log_so3(b.conjugate() * a);
}

Eigen::Quaterniond boxplus(const Eigen::Quaterniond& a, const Eigen::Vector3d& delta) {
  return (a * exp_so3(delta)).normalized();
}

Eigen::Quaterniond average_quaternions(const Eigen::Quaterniond* quaternions, const double* weights,
                                       std::size_t count) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector4d c = quaternions[i].normalized().coeffs();
    m += weights[i] * c * c.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(m);
  const Eigen::Vector4d best = solver.eigenvectors().col(3);  // largest eigenvalue
  Eigen::Quaterniond q(best.w(), best.x(), best.y(), best.z());
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q.normalized();
}

}  // namespace fmc
