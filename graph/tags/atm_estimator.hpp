// The ATM module (paper Sec. 3.3): per stereo frame, AprilTag detection in the
// left and right images in parallel (one detector per camera), then one of
//   single_tag     Case 1: the largest tag, left camera only;
//   bundle_mono    Case 2: the bundle's union pose (Eq. 18-19), left camera;
//   bundle_stereo  Case 3: Eq. 18-19 per camera, Eq. 20-21, the stereo gate,
//                  Eq. 22 (the paper's ATM);
//   joint          Case 4: every corner of every bundle in both cameras in
//                  one robust reprojection solve, with a covariance, then
//                  (with the images) the photometric refinement over every
//                  pixel of the tags (graph/tags/photometric_tag_refiner.hpp).
// Each frame gives an AtmMeasurement whose verdict says whether it is a fix.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/tag_map.hpp"
#include "frontends/sensor_stream.hpp"
#include "frontends/tag_detector.hpp"
#include "graph/tags/joint_tag_estimator.hpp"
#include "graph/tags/photometric_tag_refiner.hpp"
#include "graph/tags/tag_search.hpp"

namespace fmc {

enum class AtmCase { kSingleTag, kBundleMono, kBundleStereo, kJoint };
const char* to_string(AtmCase c);
// A case by its name (single_tag, bundle_mono, bundle_stereo, joint).
std::optional<AtmCase> atm_case_named(const std::string& name);
AtmCase read_atm_case(const ConfigNode& node);

enum class AtmVerdict {
  kAccepted,
  kNoTags,         // no mapped tag in view
  kSingleCamera,   // Case 3 needs the bundle in both images
  kGateRejected,   // Case 3: left and right disagree by more than the gate
  kAmbiguous,      // Case 4: the other planar solution fits nearly as well
  kUncertain,      // Case 4: the covariance's position sigma is over the limit
  kNotConverged,   // Case 4: the solve failed
  kTooFewTags,     // Case 4: fewer tag views (tags x cameras) than min_tag_views
  kScaleMismatch,  // Cases 3-4: the stereo pair measures the tags at another size than the map
};
const char* to_string(AtmVerdict v);

struct AtmSettings {
  TagDetectorSettings detector;
  AtmCase estimator = AtmCase::kBundleStereo;
  double stereo_gate_m = 0.1;  // delta of Sec. 3.3
  // Cases 3-4: a bundle whose tags the stereo pair measures at more than this
  // factor from their mapped size gives no fix (a size in the wrong unit;
  // frontends/tag_pose.hpp stereo_tag_scale), counted as scale_mismatch; a
  // unit slip is 10x or more (docs/decisions/atm_stereo_scale_gate.md).
  double stereo_scale_gate = 1.5;
  double stereo_scale_min_disparity_px = 4.0;
  // Cases 2-3: how each tag's planar solution is chosen for Eq. 18
  // (frontends/tag_pose.hpp).
  UnionChoice union_choice = UnionChoice::kUnionCost;
  JointTagSettings joint;
  PhotometricTagSettings photometric;  // Case 4's refinement over the tags' pixels
  double min_ambiguity_ratio = 1.5;    // Case 4: below this the fix is ambiguous
  double max_position_sigma_m = 0.2;   // Case 4: above this the fix is too uncertain
  // Case 4: one tag in one camera is refused. Its tilt is second-order in the
  // corners when the tag is small (10 px at 6.5 m), so the fix can be off by
  // distance x tilt error (metres) while its linearised covariance says
  // decimetres: on the cloudy Zigzag six such fixes were off by 3-6 m with a
  // position sigma of 0.11-0.18 m and passed every other check.
  int min_tag_views = 2;
  bool parallel = true;      // left and right detection in two threads
  TagSearchSettings search;  // where in the images the pipeline looks for tags
};

AtmSettings read_atm_settings(const ConfigNode& node);

struct AtmMeasurement {
  TimeNs t = 0;
  AtmCase estimator = AtmCase::kBundleStereo;
  AtmVerdict verdict = AtmVerdict::kNoTags;
  Pose T_world_body;
  Matrix6d covariance = Matrix6d::Zero();  // joint only: [p world; theta world]
  bool has_covariance = false;
  int tags_used = 0, corners_used = 0, cameras_used = 0;
  int unknown_ids = 0;             // detections whose id is not in the map
  std::string bundle;              // the bundle used (Cases 1-3), or "all"
  double stereo_difference_m = 0;  // Case 3: |p_left - p_right|
  double stereo_scale = 0;         // Cases 3-4: stereo / mapped tag size (0: not measured)
  double ambiguity_ratio = 0;      // per-tag IPPE (Cases 1-3, worst tag) or joint (Case 4)
  double rms_px = 0;               // Case 4: corner reprojection RMS
  bool photometric = false;        // Case 4: the pose is the photometric refinement's
  int pixels_used = 0;             // Case 4 photometric: pixels fitted
  double rms_dn = 0;               // Case 4 photometric: brightness residual RMS
  // Case 4's quality figure: sqrt(trace) of the position covariance, metres.
  double position_sigma_m = 0;
  // An accepted estimate's corners (the bundle used in the cameras used; every
  // mapped tag for Case 4), for tags inside the window (anchored_bundle_tag).
  std::vector<BundleTagMeasurement> corners;
  bool accepted() const { return verdict == AtmVerdict::kAccepted; }
};

// An accepted measurement as the fusion graph's `atm` source: the values of
// GlobalPoseGraph::add_measurement ([p, q_xyzw] of T_world_body) and the
// covariance in the absolute_pose residual's tangent ([p world; rotation in
// the body frame], Eq. 25), from the joint estimate's [p; rotation in world].
std::vector<double> atm_fix_values(const AtmMeasurement& m);
Matrix6d atm_fix_covariance(const AtmMeasurement& m);

class AtmEstimator {
 public:
  AtmEstimator(AtmSettings settings, CameraChain cameras, TagMap map);
  ~AtmEstimator();
  AtmEstimator(const AtmEstimator&) = delete;
  AtmEstimator& operator=(const AtmEstimator&) = delete;

  // Detects in both images (in parallel) and estimates; with `search`, only
  // where it says (graph/tags/tag_search.hpp; an empty search detects nothing).
  AtmMeasurement process(const StereoFrame& frame, const TagSearch* search = nullptr) const;
  // The estimate from detections already made (left, right); Case 4 refines
  // photometrically when it is given the images they were made in.
  AtmMeasurement estimate(TimeNs t, const std::vector<TagDetection>& left,
                          const std::vector<TagDetection>& right,
                          const cv::Mat* left_image = nullptr,
                          const cv::Mat* right_image = nullptr) const;
  const AtmSettings& settings() const { return settings_; }

 private:
  // The body's world pose from the camera's pose of a mapped bundle.
  Pose body_from(int camera, std::size_t bundle, const Pose& T_cam_bundle) const;
  // Whether the stereo pair measures the bundle's tags at another size than
  // the map's (then m says so).
  bool scale_refused(const std::vector<TagObservation>& obs, std::size_t bundle,
                     AtmMeasurement& m) const;
  // The configured case's estimate from the observations (both cameras).
  void estimate_case(const std::vector<TagObservation>& obs, const cv::Mat* left_image,
                     const cv::Mat* right_image, AtmMeasurement& m) const;
  void estimate_stereo(const std::vector<TagObservation>& obs, AtmMeasurement& m) const;
  void estimate_joint(const std::vector<TagObservation>& obs, const cv::Mat* left_image,
                      const cv::Mat* right_image, AtmMeasurement& m) const;

  AtmSettings settings_;
  CameraChain cameras_;
  TagMap map_;
  std::vector<CameraModel> models_;
  std::unique_ptr<TagDetector> detectors_[2];
  std::unique_ptr<PhotometricTagRefiner> refiner_;  // Case 4 with photometric.enabled
};

}  // namespace fmc
