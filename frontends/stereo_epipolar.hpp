// A left-right KLT match solves for a 2D shift, but a stereo match has one
// unknown: the inverse depth along the left ray, whose right-image points lie
// on the epipolar curve. Along an oblique edge the 2D match slides freely (the
// aperture problem) and the slide shows as disparity error; the point of the
// curve nearest to the match in the metric of the tracking window's structure
// tensor G (the match's information, KLT's error covariance being ~ G^-1)
// moves it back along the edge onto the curve: a corner barely moves, an
// oblique edge point slides to where the edge meets the curve, and an edge
// parallel to the curve measures no disparity at all (information_ratio ~ 0).
#pragma once

#include <Eigen/Core>
#include <optional>

#include "core/camera_model.hpp"
#include "core/pose.hpp"

namespace fmc {

struct EpipolarMatch {
  Eigen::Vector2d right_px;    // on the epipolar curve
  double inverse_depth = 0.0;  // along the left ray, 1/m (the left camera's z)
  // The window's information along the curve over its strongest eigenvalue:
  // 1 at a corner or an edge across the curve, ~0 at an edge along it.
  double information_ratio = 0.0;
  double moved_px = 0.0;  // from the 2D match to the curve
};

// The epipolar-curve point for the 2D match left_px -> right_px, with G the
// structure tensor of the left tracking window; nullopt when the curve is not
// in front of the right camera or the solution lies behind infinity
// (negative inverse depth beyond `min_inverse_depth`).
std::optional<EpipolarMatch> snap_to_epipolar_curve(
    const CameraModel& left, const CameraModel& right, const Pose& T_right_left,
    const Eigen::Vector2d& left_px, const Eigen::Vector2d& right_px, const Eigen::Matrix2d& G,
    double min_inverse_depth = -0.01);

}  // namespace fmc
