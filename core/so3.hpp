// SO(3) on Eigen, Hamilton quaternions stored x,y,z,w (Eigen's layout). The
// tangent space is the axis-angle vector; exp/log are exact (no small-angle
// approximation except the Taylor branch near zero).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fmc {

// Skew-symmetric matrix: hat(a) * b == a.cross(b).
Eigen::Matrix3d hat(const Eigen::Vector3d& a);

// Rotation by the axis-angle vector omega (angle |omega|).
Eigen::Quaterniond exp_so3(const Eigen::Vector3d& omega);

// Axis-angle vector of q, angle in [0, pi]. Inverse of exp_so3.
Eigen::Vector3d log_so3(const Eigen::Quaterniond& q);

// Spherical linear interpolation from q0 (t = 0) to q1 (t = 1) along the
// shorter arc.
Eigen::Quaterniond slerp(const Eigen::Quaterniond& q0, const Eigen::Quaterniond& q1, double t);

// a [-] b = log(b^-1 a): the body-frame rotation vector that takes b to a.
Eigen::Vector3d boxminus(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// a [+] delta = a * exp(delta).
Eigen::Quaterniond boxplus(const Eigen::Quaterniond& a, const Eigen::Vector3d& delta);

// Weighted mean rotation: the unit quaternion maximising sum w_i (q . q_i)^2
// (the eigenvector method of Markley et al.), robust to sign ambiguity.
Eigen::Quaterniond average_quaternions(const Eigen::Quaterniond* quaternions, const double* weights,
                                       std::size_t count);

}  // namespace fmc
