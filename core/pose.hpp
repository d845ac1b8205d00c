// Rigid-body poses: T_a_b maps points from frame b into frame a,
// p_a = T_a_b * p_b, and T_a_c = T_a_b * T_b_c.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/time.hpp"

namespace fmc {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct Pose {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();

  Pose() = default;
  Pose(const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation)
      : p(position), q(orientation.normalized()) {}
  static Pose from_matrix(const Eigen::Matrix4d& T);

  Pose inverse() const;
  Pose operator*(const Pose& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const { return q * point + p; }
  Eigen::Matrix4d matrix() const;
};

// a [-] b = [p_a - p_b; log(q_b^-1 q_a)], the residual convention of Eq. 25:
// position difference in the outer frame, rotation difference in the body frame.
Vector6d boxminus(const Pose& a, const Pose& b);

// Inverse of boxminus: b [+] d.
Pose boxplus(const Pose& b, const Vector6d& delta);

// What is wrong with a recorded pose (a file's line, a bag's message), or ""
// when it is usable: a non-finite value, or a quaternion whose norm is far
// from 1 (a zero quaternion is no orientation; normalising it gives NaN).
std::string recorded_pose_problem(const Eigen::Vector3d& p, const Eigen::Quaterniond& q);

// Position linearly, orientation by SLERP; t = 0 gives a, t = 1 gives b.
Pose interpolate(const Pose& a, const Pose& b, double t);

struct StampedPose {
  TimeNs t = 0;
  Pose pose;
};

using Trajectory = std::vector<StampedPose>;

// Pose at time t of a time-sorted trajectory by interpolation between its two
// bracketing samples; false when t lies outside [front.t, back.t].
bool interpolate_at(const Trajectory& trajectory, TimeNs t, Pose* out);

}  // namespace fmc
