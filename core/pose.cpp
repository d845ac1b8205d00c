#include "core/pose.hpp"

#include <algorithm>

#include "core/so3.hpp"

namespace fmc {

Pose Pose::from_matrix(const Eigen::Matrix4d& T) {
  return Pose(T.block<3, 1>(0, 3), Eigen::Quaterniond(T.block<3, 3>(0, 0)));
}

Pose Pose::inverse() const {
  const Eigen::Quaterniond q_inv = q.conjugate();
  return Pose(-(q_inv * p), q_inv);
}

Pose Pose::operator*(const Pose& other) const { return Pose(q * other.p + p, q * other.q); }

Eigen::Matrix4d Pose::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = q.toRotationMatrix();
  T.block<3, 1>(0, 3) = p;
  return T;
}

Vector6d boxminus(const Pose& a, const Pose& b) {
  Vector6d d;
  d.head<3>() = a.p - b.p;
  d.tail<3>() = boxminus(a.q, b.q);
  return d;
}

std::string recorded_pose_problem(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  if (!p.allFinite() || !q.coeffs().allFinite()) return "non-finite position or orientation";
  const double norm = q.norm();
  if (norm < 0.5 || norm > 1.5) return "quaternion norm " + std::to_string(norm) + " is far from 1";
  return "";
}

Pose boxplus(const Pose& b, const Vector6d& delta) {
  return Pose(b.p + delta.head<3>(), boxplus(b.q, Eigen::Vector3d(delta.tail<3>())));
}

Pose interpolate(const Pose& a, const Pose& b, double t) {
  return Pose((1.0 - t) * a.p + t * b.p, slerp(a.q, b.q, t));
}

bool interpolate_at(const Trajectory& trajectory, TimeNs t, Pose* out) {
  if (trajectory.empty() || t < trajectory.front().t || t > trajectory.back().t) return false;
  const auto after = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                                      [](const StampedPose& s, TimeNs v) { return s.t < v; });
  if (after->t == t) {
    *out = after->pose;
    return true;
  }
  const auto before = after - 1;
  const double alpha =
      static_cast<double>(t - before->t) / static_cast<double>(after->t - before->t);
  *out = interpolate(before->pose, after->pose, alpha);
  return true;
}

}  // namespace fmc
