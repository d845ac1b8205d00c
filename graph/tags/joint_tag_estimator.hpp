// Case 4, beyond the paper: one estimate of the camera body's world pose from
// every detected corner of every mapped tag in both cameras, minimising the
// reprojection error in pixels through each camera's distortion model (the
// bundle_tag factor) under a robust loss. Gives a covariance, a planar
// ambiguity figure (the cost of the best solution reached from the other
// planar start over the cost of the solution) and the RMS reprojection error.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"
#include "factors/bundle_tag_factor.hpp"
#include "factors/registries.hpp"
#include "frontends/tag_pose.hpp"

namespace fmc {

struct JointTagSettings {
  double corner_sigma_px = 0.25;  // corner noise (rendered: 0.2-0.3 px): whitening, covariance
  double huber_px = 1.5;          // robust loss threshold, pixels
  int max_iterations = 20;
  // The factor type of each corner (`atm.corner_factor`, from the registry):
  // it ties the body's world pose and takes a BundleTagMeasurement, as
  // bundle_tag (the default) does.
  std::shared_ptr<const FactorType> corner_factor = std::make_shared<BundleTagFactor>();
};

// Whether `type` can be the joint estimator's corner factor: it ties one
// pose, takes the 21-value bundle_tag measurement and gives a pixel residual.
bool fits_corner_factor(const FactorType& type);

// The registered type `node` names (`atm.corner_factor`) as the joint
// estimator's corner factor; fails naming the line when it is unknown or does
// not tie one pose and take the bundle_tag measurement.
std::shared_ptr<const FactorType> corner_factor_type(const Registries& registries,
                                                     const ConfigNode& node);

struct JointTagEstimate {
  Pose T_world_body;
  // Tangent [delta_p (world), delta_theta (world, left-multiplied)], m^2 / rad^2.
  Matrix6d covariance = Matrix6d::Zero();
  bool has_covariance = false;
  double rms_px = 0.0;
  int corners = 0;
  double cost = 0.0;
  // Cost of the best other minimum over this one's (large: unambiguous);
  // infinity when every start converged to this pose.
  double ambiguity_ratio = 0.0;
  bool converged = false;
};

// Each corner of `observations` as a bundle_tag measurement: its pixel, where
// the map puts it in the world, and the camera that saw it (four per
// observation, in corner order).
std::vector<BundleTagMeasurement> tag_corner_measurements(
    const std::vector<TagObservation>& observations, const TagMap& map, const CameraChain& cameras);

// Solved from `initial` and from each of `alternatives` (planar starts: the
// bundle's union pose and its alternative, each tag's two IPPE solutions);
// the least-cost minimum is the estimate, the next distinct one sets the
// ambiguity ratio. A single pair of starts is not enough: on small tags both
// of a bundle's starts can fall into the wrong basin (cloudy Zigzag, 57.2 s:
// two minima 2.2 m apart with costs 29.7 and 31.0, the bundle's two starts
// both reaching the wrong one, each single tag's two starts one each).
JointTagEstimate estimate_joint_tag_pose(const std::vector<TagObservation>& observations,
                                         const TagMap& map, const CameraChain& cameras,
                                         const Pose& initial, const std::vector<Pose>& alternatives,
                                         const JointTagSettings& settings);

}  // namespace fmc
