// Stereo triangulation of a feature at true scale (SVIO's first frame, Sec.
// 3.2.2): the linear (DLT) solution from the two undistorted
// observations and the stereo extrinsic, with the checks a landmark must pass.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "core/pose.hpp"

namespace fmc {

struct StereoTriangulationLimits {
  double min_depth_m = 0.2;
  double max_depth_m = 60.0;
  double max_reprojection = 2.0 / 430.0;  // normalized units (~2 px)
};

// The point in the left camera frame; nullopt when it is behind either
// camera, out of the depth range or inconsistent with an observation.
std::optional<Eigen::Vector3d> triangulate_stereo(const Eigen::Vector2d& left_normalized,
                                                  const Eigen::Vector2d& right_normalized,
                                                  const Pose& T_right_left,
                                                  const StereoTriangulationLimits& limits = {});

}  // namespace fmc
