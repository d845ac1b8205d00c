// Camera poses from AprilTag detections, the paper's way (Sec. 3.3):
//  - per tag: both planar (IPPE) solutions from the undistorted corners;
//  - per bundle and camera: the union pose of Eq. 18-19 over the member tags;
//  - per stereo pair: the camera-body world pose from each camera (Eq. 20-21),
//    the stereo gate, and the average (Eq. 22).
// No Ceres here: the joint estimator (Case 4) is graph/tags/joint_tag_estimator.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"
#include "frontends/tag_detector.hpp"

namespace fmc {

// A detection of a mapped tag in one camera.
struct TagObservation {
  int camera = 0;                   // 0 left, 1 right
  std::size_t bundle = 0, tag = 0;  // indices into the TagMap
  TagDetection detection;
  std::array<Eigen::Vector2d, 4> normalized;  // undistorted normalized corners
};

// Both solutions of the planar pose problem for one square tag (IPPE), the
// better first; errors are RMS corner reprojection errors in normalized units.
struct PlanarTagPose {
  Pose T_cam_tag;
  double error = 0.0;
  Pose T_cam_tag_alternative;
  double alternative_error = 0.0;
  // alternative_error / error: near 1 the two are indistinguishable (the
  // near-perpendicular ambiguity of Sec. 3.3).
  double ambiguity_ratio() const;
};

// The detections of mapped tags, undistorted; `unknown_ids` counts the rest.
std::vector<TagObservation> observe_tags(const std::vector<TagDetection>& detections, int camera,
                                         const CameraModel& model, const TagMap& map,
                                         int* unknown_ids);

// Corner k of a square tag in its own frame, in our detection order (see
// frontends/tag_detector.hpp).
Eigen::Vector3d tag_corner(double size_m, std::size_t k);

// OpenCV's rotation vector and translation (CV_64F, 3x1) as a Pose.
Pose pose_from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec);

PlanarTagPose estimate_tag_pose(const TagObservation& observation, double tag_size_m);

// Eq. 18-19: the T_cam_bundle minimising sum_i |p - p_i|^2 + |vec(q^-1 q_i)|^2
// over the member tags' bundle-pose measurements T_cam_tag_i T_bundle_tag_i^-1:
// the mean position and the quaternion maximising sum_i (q . q_i)^2 (the
// principal eigenvector of sum_i q_i q_i^T), which is that minimum exactly
// since |vec(q^-1 q_i)|^2 = 1 - (q . q_i)^2.
Pose union_bundle_pose(const std::vector<Pose>& T_cam_bundle_measurements);

// Eq. 18 over the planar ambiguity too: each tag offers its two IPPE
// solutions as bundle-pose measurements, and the union is taken over one
// choice per tag. `kUnionCost` keeps the choice whose Eq. 18 cost is least,
// ties (a single tag: both choices cost 0) going to the smaller summed
// reprojection error. The coplanar tags of a far bundle flip alike, so the
// all-flipped choice is about as self-consistent as the right one and wins
// half the time; `kReprojection` keeps the choice whose union reprojects the
// bundle's corners best (the bundle's 2.25x span separates the two tilts).
// `alternative` is the best union with the first tag's choice reversed (put
// the most reliable tag first).
enum class UnionChoice { kUnionCost, kReprojection };
struct BundleUnion {
  Pose T_cam_bundle, alternative;
  double cost = 0.0, alternative_cost = 0.0;
};
struct TagPoseCandidates {
  std::array<Pose, 2> T_cam_bundle;  // from the tag's better and other IPPE solution
  std::array<double, 2> error;       // their reprojection errors
  // For kReprojection: the tag's corners in the bundle frame and where they
  // were seen (normalized image coordinates).
  std::array<Eigen::Vector3d, 4> corners_in_bundle;
  std::array<Eigen::Vector2d, 4> observed_normalized;
};
BundleUnion union_bundle_pose(const std::vector<TagPoseCandidates>& candidates,
                              UnionChoice choice = UnionChoice::kUnionCost);

// The Eq. 18 cost of a union against its measurements.
double union_cost(const Pose& T_est, const std::vector<Pose>& measurements);

// Eq. 20-21: T_world_body = T_world_bundle (T_cam_bundle)^-1 T_cam_body.
Pose body_pose_from_camera(const Pose& T_world_bundle, const Pose& T_cam_bundle,
                           const Pose& T_cam_body);

// Eq. 22: mean position, SLERP(q1, q2, 0.5).
Pose average_stereo_poses(const Pose& from_left, const Pose& from_right);

// The size of a bundle's tags as the stereo pair measures it, against the
// map's: for each tag of `bundle` seen in both cameras, the mean depth of its
// corners triangulated (no size involved) over the mean depth of its planar
// pose with the mapped size; `ratio` is the median over such tags. A
// monocular pose scales with the size it is given, so a size in the wrong
// unit (0.016 for 0.16 m) moves every fix along the rays while the left and
// right poses still agree within the baseline; the stereo depth does not
// scale. Only tags whose corners have at least `min_disparity_px` of
// disparity count (at 4 px and ~0.3 px of corner noise the mean depth of four
// corners is within ~10 %). nullopt: no such tag.
struct StereoTagScale {
  double ratio = 1.0;
  int tags = 0;
};
std::optional<StereoTagScale> stereo_tag_scale(const std::vector<TagObservation>& observations,
                                               std::size_t bundle, const TagMap& map,
                                               const Pose& T_right_left, double focal_px,
                                               double min_disparity_px);

}  // namespace fmc
