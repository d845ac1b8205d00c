// Case 4, beyond the paper: one estimate of the camera body's world pose from
// every detected corner of every mapped tag in both cameras, minimising the
// reprojection error in pixels through each camera's distortion model (the
// bundle_tag factor) under a robust loss. Gives a covariance, a planar
// ambiguity figure (the cost of the best solution reached from the other
// planar start over the cost of the solution) and the RMS reprojection error.
#pragma once

#include <optional>
#include <vector>

#include "core/calibration.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"
#include "frontends/tag_pose.hpp"

namespace fmc {

struct JointTagSettings {
  double corner_sigma_px = 0.25;  // corner noise (rendered: 0.2-0.3 px): whitening, covariance
  double huber_px = 1.5;          // robust loss threshold, pixels
  int max_iterations = 20;
};

struct JointTagEstimate {
  Pose T_world_body;
  // Tangent [delta_p (world), delta_theta (world, left-multiplied)], m^2 / rad^2.
  Matrix6d covariance = Matrix6d::Zero();
  bool has_covariance = false;
  double rms_px = 0.0;
  int corners = 0;
  double cost = 0.0;
  // Cost of the alternative solution over this one's (large: unambiguous);
  // infinity when the alternative start converged to the same pose.
  double ambiguity_ratio = 0.0;
  bool converged = false;
};

// `initial` and `alternative`: the two planar starts (e.g. from the largest
// tag's two IPPE solutions).
JointTagEstimate estimate_joint_tag_pose(const std::vector<TagObservation>& observations,
                                         const TagMap& map, const CameraChain& cameras,
                                         const Pose& initial,
                                         const std::optional<Pose>& alternative,
                                         const JointTagSettings& settings);

}  // namespace fmc
