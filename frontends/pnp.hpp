// Camera pose from known 3D points and their undistorted observations
// (SVIO's first frames, Sec. 3.2.2): EPnP inside RANSAC, refined on the
// inliers by Levenberg-Marquardt (OpenCV), in normalized coordinates.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/pose.hpp"

namespace fmc {

struct PnpResult {
  Pose T_cam_world;
  std::vector<int> inliers;  // indices into the inputs
};

// `threshold_normalized`: the inlier reprojection error in normalized units
// (pixels / focal length). nullopt when fewer than 6 points or no consensus.
std::optional<PnpResult> solve_pnp_ransac(const std::vector<Eigen::Vector3d>& points_world,
                                          const std::vector<Eigen::Vector2d>& normalized,
                                          double threshold_normalized, unsigned long long seed);

}  // namespace fmc
