#include "graph/tags/atm_estimator.hpp"

#include <future>
#include <limits>
#include <map>

#include "core/error.hpp"

namespace fmc {

const char* to_string(AtmCase c) {
  switch (c) {
    case AtmCase::kSingleTag:
      return "single_tag";
    case AtmCase::kBundleMono:
      return "bundle_mono";
    case AtmCase::kBundleStereo:
      return "bundle_stereo";
    case AtmCase::kJoint:
      return "joint";
  }
  return "?";
}

const char* to_string(AtmVerdict v) {
  switch (v) {
    case AtmVerdict::kAccepted:
      return "accepted";
    case AtmVerdict::kNoTags:
      return "no_tags";
    case AtmVerdict::kSingleCamera:
      return "single_camera";
    case AtmVerdict::kGateRejected:
      return "gate_rejected";
    case AtmVerdict::kAmbiguous:
      return "ambiguous";
    case AtmVerdict::kUncertain:
      return "uncertain";
    case AtmVerdict::kNotConverged:
      return "not_converged";
    case AtmVerdict::kTooFewTags:
      return "too_few_tags";
    case AtmVerdict::kScaleMismatch:
      return "scale_mismatch";
  }
  return "?";
}

std::optional<AtmCase> atm_case_named(const std::string& name) {
  for (const AtmCase c :
       {AtmCase::kSingleTag, AtmCase::kBundleMono, AtmCase::kBundleStereo, AtmCase::kJoint}) {
    if (name == to_string(c)) return c;
  }
  return std::nullopt;
}

AtmCase read_atm_case(const ConfigNode& node) {
  const std::string name = node.as<std::string>();
  if (const auto c = atm_case_named(name)) return *c;
  node.fail("unknown estimator '" + name +
            "' (valid: single_tag, bundle_mono, bundle_stereo, joint)");
}

AtmSettings read_atm_settings(const ConfigNode& n) {
  // corner_factor names a registered type: the pipeline resolves it
  // (corner_factor_type).
  n.expect_keys({"detector", "estimator", "stereo_gate_m", "corner_sigma_px", "huber_px",
                 "corner_factor", "max_iterations", "min_ambiguity_ratio", "max_position_sigma_m",
                 "parallel", "photometric", "min_tag_views", "union_choice", "search",
                 "stereo_scale_gate", "stereo_scale_min_disparity_px"});
  AtmSettings s;
  if (const auto d = n.find("detector")) s.detector = read_tag_detector_settings(*d);
  if (const auto e = n.find("estimator")) s.estimator = read_atm_case(*e);
  s.stereo_gate_m = n.get_or("stereo_gate_m", s.stereo_gate_m);
  if (!(s.stereo_gate_m > 0.0)) n["stereo_gate_m"].fail("must be positive");
  s.stereo_scale_gate = n.get_or("stereo_scale_gate", s.stereo_scale_gate);
  if (!(s.stereo_scale_gate > 1.0))
    n["stereo_scale_gate"].fail("must exceed 1 (a factor between stereo and mapped tag size)");
  s.stereo_scale_min_disparity_px =
      n.get_or("stereo_scale_min_disparity_px", s.stereo_scale_min_disparity_px);
  if (!(s.stereo_scale_min_disparity_px > 0.0))
    n["stereo_scale_min_disparity_px"].fail("must be positive");
  if (const auto u = n.find("union_choice")) {
    const std::string name = u->as<std::string>();
    if (name == "union_cost") {
      s.union_choice = UnionChoice::kUnionCost;
    } else if (name == "reprojection") {
      s.union_choice = UnionChoice::kReprojection;
    } else {
      u->fail("unknown choice '" + name + "' (valid: union_cost, reprojection)");
    }
  }
  s.joint.corner_sigma_px = n.get_or("corner_sigma_px", s.joint.corner_sigma_px);
  if (!(s.joint.corner_sigma_px > 0.0)) n["corner_sigma_px"].fail("must be positive");
  s.joint.huber_px = n.get_or("huber_px", s.joint.huber_px);
  if (!(s.joint.huber_px > 0.0)) n["huber_px"].fail("must be positive");
  s.joint.max_iterations = n.get_or("max_iterations", s.joint.max_iterations);
  if (s.joint.max_iterations < 1) n["max_iterations"].fail("must be at least 1");
  s.min_ambiguity_ratio = n.get_or("min_ambiguity_ratio", s.min_ambiguity_ratio);
  s.max_position_sigma_m = n.get_or("max_position_sigma_m", s.max_position_sigma_m);
  if (!(s.max_position_sigma_m > 0.0)) n["max_position_sigma_m"].fail("must be positive");
  s.min_tag_views = n.get_or("min_tag_views", s.min_tag_views);
  if (s.min_tag_views < 1) n["min_tag_views"].fail("must be at least 1");
  s.parallel = n.get_or("parallel", s.parallel);
  if (const auto search = n.find("search")) s.search = read_tag_search_settings(*search);
  if (const auto p = n.find("photometric")) {
    // factor names a registered type: the pipeline resolves it
    // (photometric_factor_type).
    p->expect_keys({"enabled", "max_pixels_per_tag", "sigma_dn", "huber_dn", "max_iterations",
                    "max_correction_m", "max_correction_rad", "max_correction_sigmas", "factor"});
    PhotometricTagSettings& ph = s.photometric;
    const auto positive = [&](const char* key, double* value) {
      *value = p->get_or(key, *value);
      if (!(*value > 0.0)) (*p)[key].fail("must be positive");
    };
    ph.enabled = p->get_or("enabled", ph.enabled);
    ph.max_pixels_per_tag = p->get_or("max_pixels_per_tag", ph.max_pixels_per_tag);
    if (ph.max_pixels_per_tag < 16) (*p)["max_pixels_per_tag"].fail("must be at least 16");
    ph.max_iterations = p->get_or("max_iterations", ph.max_iterations);
    if (ph.max_iterations < 1) (*p)["max_iterations"].fail("must be at least 1");
    positive("sigma_dn", &ph.sigma_dn);
    positive("huber_dn", &ph.huber_dn);
    positive("max_correction_m", &ph.max_correction_m);
    positive("max_correction_rad", &ph.max_correction_rad);
    positive("max_correction_sigmas", &ph.max_correction_sigmas);
  }
  return s;
}

namespace {

double quad_area_px(const TagDetection& d) {
  double a = 0.0;
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d& p = d.corners[k];
    const Eigen::Vector2d& q = d.corners[(k + 1) % 4];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a);
}

bool smaller_quad(const TagObservation* a, const TagObservation* b) {
  return quad_area_px(a->detection) < quad_area_px(b->detection);
}

// Case 2 for one camera and one bundle (Eq. 18-19), with the largest tag's
// alternative planar solution carried to the bundle (for Case 4's check).
struct CameraBundlePose {
  Pose T_cam_bundle, T_cam_bundle_alternative;
  int tags = 0;
  double worst_ambiguity = std::numeric_limits<double>::infinity();
};

std::optional<CameraBundlePose> bundle_pose_in_camera(const std::vector<TagObservation>& obs,
                                                      int camera, std::size_t bundle,
                                                      const TagMap& map, bool largest_only,
                                                      UnionChoice choice) {
  std::vector<const TagObservation*> members;
  for (const auto& o : obs) {
    if (o.camera == camera && o.bundle == bundle) members.push_back(&o);
  }
  if (members.empty()) return std::nullopt;
  const auto largest = std::max_element(members.begin(), members.end(), smaller_quad);
  std::iter_swap(members.begin(), largest);  // the largest tag first
  if (largest_only) members.resize(1);
  CameraBundlePose out;
  std::vector<TagPoseCandidates> candidates;
  for (const TagObservation* o : members) {
    const TagInBundle& tag = map.bundles[bundle].tags[o->tag];
    const PlanarTagPose pose = estimate_tag_pose(*o, tag.size_m);
    TagPoseCandidates c;
    c.T_cam_bundle = {pose.T_cam_tag * tag.T_bundle_tag.inverse(),
                      pose.T_cam_tag_alternative * tag.T_bundle_tag.inverse()};
    c.error = {pose.error, pose.alternative_error};
    for (std::size_t k = 0; k < 4; ++k) {
      c.corners_in_bundle[k] = tag.T_bundle_tag * tag_corner(tag.size_m, k);
      c.observed_normalized[k] = o->normalized[k];
    }
    candidates.push_back(c);
    out.worst_ambiguity = std::min(out.worst_ambiguity, pose.ambiguity_ratio());
  }
  if (largest_only) {  // Case 1: the better planar solution, as AprilTag 2 does
    out.T_cam_bundle = candidates[0].T_cam_bundle[0];
    out.T_cam_bundle_alternative = candidates[0].T_cam_bundle[1];
  } else {  // Eq. 18-19, the bundle's layout choosing each tag's planar solution
    const BundleUnion u = union_bundle_pose(candidates, choice);
    out.T_cam_bundle = u.T_cam_bundle;
    out.T_cam_bundle_alternative = u.alternative;
  }
  out.tags = static_cast<int>(members.size());
  return out;
}

// The bundle seen by the most tags (in `camera`, or in both when -1).
std::optional<std::size_t> busiest_bundle(const std::vector<TagObservation>& obs, int camera) {
  std::map<std::size_t, int> count;
  for (const auto& o : obs) {
    if (camera < 0 || o.camera == camera) ++count[o.bundle];
  }
  std::optional<std::size_t> best;
  int most = 0;
  for (const auto& [bundle, n] : count) {
    if (n > most) {
      most = n;
      best = bundle;
    }
  }
  return best;
}

}  // namespace

std::vector<double> atm_fix_values(const AtmMeasurement& m) {
  const Pose& T = m.T_world_body;
  return {T.p.x(), T.p.y(), T.p.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()};
}

Matrix6d atm_fix_covariance(const AtmMeasurement& m) {
  // q (+) theta_world = exp(theta_world) q = q exp(R^T theta_world).
  Matrix6d J = Matrix6d::Identity();
  J.bottomRightCorner<3, 3>() = m.T_world_body.q.toRotationMatrix().transpose();
  return J * m.covariance * J.transpose();
}

AtmEstimator::AtmEstimator(AtmSettings settings, CameraChain cameras, TagMap map)
    : settings_(std::move(settings)), cameras_(std::move(cameras)), map_(std::move(map)) {
  if (cameras_.cameras.size() < 2) throw Error("the ATM needs a stereo camchain (cam0, cam1)");
  for (int i = 0; i < 2; ++i) {
    models_.emplace_back(cameras_.cameras[static_cast<std::size_t>(i)]);
    detectors_[i] = std::make_unique<TagDetector>(settings_.detector);
  }
  if (settings_.estimator == AtmCase::kJoint && settings_.photometric.enabled)
    refiner_ = std::make_unique<PhotometricTagRefiner>(map_, cameras_, settings_.photometric);
}

AtmEstimator::~AtmEstimator() = default;

AtmMeasurement AtmEstimator::process(const StereoFrame& frame, const TagSearch* search) const {
  for (int i = 0; i < 2; ++i) {
    const cv::Mat& image = i == 0 ? frame.left : frame.right;
    const CameraModel& m = models_[static_cast<std::size_t>(i)];
    if (image.cols != m.width() || image.rows != m.height())
      throw InputError("stereo frame " + std::to_string(frame.t) + ": cam" + std::to_string(i) +
                       " image is " + std::to_string(image.cols) + "x" +
                       std::to_string(image.rows) + ", the calibration says " +
                       std::to_string(m.width()) + "x" + std::to_string(m.height()));
  }
  const auto detect = [&](std::size_t camera) {
    const cv::Mat& image = camera == 0 ? frame.left : frame.right;
    if (search == nullptr || search->full_frame) return detectors_[camera]->detect(image);
    if (search->regions[camera].empty()) return std::vector<TagDetection>{};
    return detectors_[camera]->detect(image, search->regions[camera]);
  };
  if (search != nullptr && search->empty()) return estimate(frame.t, {}, {});
  // Case 1 and 2 use the left camera only.
  const bool uses_right =
      settings_.estimator == AtmCase::kBundleStereo || settings_.estimator == AtmCase::kJoint;
  const bool both = search == nullptr || search->full_frame ||
                    (!search->regions[0].empty() && !search->regions[1].empty());
  if (settings_.parallel && both && uses_right) {
    auto right = std::async(std::launch::async, [&] { return detect(1); });
    const auto left = detect(0);
    return estimate(frame.t, left, right.get(), &frame.left, &frame.right);
  }
  const auto left = detect(0);
  return estimate(frame.t, left, uses_right ? detect(1) : std::vector<TagDetection>{}, &frame.left,
                  &frame.right);
}

Pose AtmEstimator::body_from(int camera, std::size_t bundle, const Pose& T_cam_bundle) const {
  return body_pose_from_camera(map_.bundles[bundle].T_world_bundle, T_cam_bundle,
                               cameras_.cameras[static_cast<std::size_t>(camera)].T_cam_imu);
}

// The tags' size as the stereo pair measures it: outside the gate the map's
// sizes are wrong (a unit) and every monocular pose with them is off.
bool AtmEstimator::scale_refused(const std::vector<TagObservation>& obs, std::size_t bundle,
                                 AtmMeasurement& m) const {
  const Pose T_right_left = cameras_.cameras[1].T_cam_imu * cameras_.cameras[0].T_cam_imu.inverse();
  const auto scale =
      stereo_tag_scale(obs, bundle, map_, T_right_left, cameras_.cameras[0].intrinsics[0],
                       settings_.stereo_scale_min_disparity_px);
  if (!scale) return false;
  m.stereo_scale = scale->ratio;
  if (scale->ratio <= settings_.stereo_scale_gate &&
      scale->ratio >= 1.0 / settings_.stereo_scale_gate)
    return false;
  m.bundle = map_.bundles[bundle].name;
  m.verdict = AtmVerdict::kScaleMismatch;
  return true;
}

AtmMeasurement AtmEstimator::estimate(TimeNs t, const std::vector<TagDetection>& left,
                                      const std::vector<TagDetection>& right,
                                      const cv::Mat* left_image, const cv::Mat* right_image) const {
  AtmMeasurement m;
  m.t = t;
  m.estimator = settings_.estimator;
  std::vector<TagObservation> obs = observe_tags(left, 0, models_[0], map_, &m.unknown_ids);
  const bool uses_right =
      settings_.estimator == AtmCase::kBundleStereo || settings_.estimator == AtmCase::kJoint;
  if (uses_right) {
    const auto r = observe_tags(right, 1, models_[1], map_, &m.unknown_ids);
    obs.insert(obs.end(), r.begin(), r.end());
  }
  estimate_case(obs, left_image, right_image, m);
  if (!m.accepted()) return m;
  // The corners behind the estimate: the bundle it used (Case 4: all), in the
  // left camera for the monocular cases.
  const bool monocular =
      settings_.estimator == AtmCase::kSingleTag || settings_.estimator == AtmCase::kBundleMono;
  std::vector<TagObservation> used;
  for (const TagObservation& o : obs)
    if ((m.bundle == "all" || map_.bundles[o.bundle].name == m.bundle) &&
        (!monocular || o.camera == 0))
      used.push_back(o);
  m.corners = tag_corner_measurements(used, map_, cameras_);
  return m;
}

void AtmEstimator::estimate_case(const std::vector<TagObservation>& obs, const cv::Mat* left_image,
                                 const cv::Mat* right_image, AtmMeasurement& m) const {
  switch (settings_.estimator) {
    case AtmCase::kSingleTag:
    case AtmCase::kBundleMono: {
      const auto bundle = busiest_bundle(obs, 0);
      if (!bundle) return;
      const auto pose =
          bundle_pose_in_camera(obs, 0, *bundle, map_, settings_.estimator == AtmCase::kSingleTag,
                                settings_.union_choice);
      m.T_world_body = body_from(0, *bundle, pose->T_cam_bundle);
      m.tags_used = pose->tags;
      m.corners_used = 4 * pose->tags;
      m.cameras_used = 1;
      m.bundle = map_.bundles[*bundle].name;
      m.ambiguity_ratio = pose->worst_ambiguity;
      m.verdict = AtmVerdict::kAccepted;
      return;
    }
    case AtmCase::kBundleStereo:
      estimate_stereo(obs, m);
      return;
    case AtmCase::kJoint:
      estimate_joint(obs, left_image, right_image, m);
      return;
  }
}

// Case 3: the busiest bundle's pose in each camera (Eq. 18-19), the body's
// from each (Eq. 20-21), their SLERP average (Eq. 22) behind the stereo gate.
void AtmEstimator::estimate_stereo(const std::vector<TagObservation>& obs,
                                   AtmMeasurement& m) const {
  const auto bundle = busiest_bundle(obs, -1);
  if (!bundle || scale_refused(obs, *bundle, m)) return;
  m.bundle = map_.bundles[*bundle].name;
  const auto l = bundle_pose_in_camera(obs, 0, *bundle, map_, false, settings_.union_choice);
  const auto r = bundle_pose_in_camera(obs, 1, *bundle, map_, false, settings_.union_choice);
  if (!l || !r) {
    m.verdict = AtmVerdict::kSingleCamera;
    m.tags_used = (l ? l->tags : 0) + (r ? r->tags : 0);
    m.cameras_used = 1;
    return;
  }
  const Pose from_left = body_from(0, *bundle, l->T_cam_bundle);   // Eq. 20
  const Pose from_right = body_from(1, *bundle, r->T_cam_bundle);  // Eq. 21
  m.stereo_difference_m = (from_left.p - from_right.p).norm();
  m.T_world_body = average_stereo_poses(from_left, from_right);  // Eq. 22
  m.tags_used = l->tags + r->tags;
  m.corners_used = 4 * m.tags_used;
  m.cameras_used = 2;
  m.ambiguity_ratio = std::min(l->worst_ambiguity, r->worst_ambiguity);
  m.verdict = m.stereo_difference_m < settings_.stereo_gate_m ? AtmVerdict::kAccepted
                                                              : AtmVerdict::kGateRejected;
}

// Case 4: one robust solve over every corner in both cameras from several
// starts, then the photometric refinement, behind the ambiguity and
// uncertainty checks.
void AtmEstimator::estimate_joint(const std::vector<TagObservation>& obs, const cv::Mat* left_image,
                                  const cv::Mat* right_image, AtmMeasurement& m) const {
  // Start from Case 2 in the camera that sees the busiest bundle best.
  const auto bundle = busiest_bundle(obs, -1);
  if (!bundle || scale_refused(obs, *bundle, m)) return;
  m.bundle = "all";
  m.tags_used = static_cast<int>(obs.size());
  bool seen[2] = {false, false};
  for (const auto& o : obs) seen[o.camera] = true;
  m.cameras_used = static_cast<int>(seen[0]) + static_cast<int>(seen[1]);
  if (m.tags_used < settings_.min_tag_views) {
    m.corners_used = 4 * m.tags_used;
    m.verdict = AtmVerdict::kTooFewTags;
    return;
  }
  int camera = 0;
  int in_left = 0, in_right = 0;
  for (const auto& o : obs) {
    if (o.bundle == *bundle) ++(o.camera == 0 ? in_left : in_right);
  }
  if (in_right > in_left) camera = 1;
  const auto start =
      bundle_pose_in_camera(obs, camera, *bundle, map_, false, settings_.union_choice);
  // Other starts: the bundle's alternative and both planar solutions of
  // the largest tag in each camera (see estimate_joint_tag_pose).
  std::vector<Pose> alternatives = {body_from(camera, *bundle, start->T_cam_bundle_alternative)};
  for (const int c : {0, 1}) {
    const TagObservation* largest = nullptr;
    for (const auto& o : obs) {
      if (o.camera == c && (largest == nullptr || smaller_quad(largest, &o))) largest = &o;
    }
    if (largest == nullptr) continue;
    const TagInBundle& tag = map_.bundles[largest->bundle].tags[largest->tag];
    const PlanarTagPose planar = estimate_tag_pose(*largest, tag.size_m);
    for (const Pose& T_cam_tag : {planar.T_cam_tag, planar.T_cam_tag_alternative})
      alternatives.push_back(body_from(c, largest->bundle, T_cam_tag * tag.T_bundle_tag.inverse()));
  }
  const JointTagEstimate joint =
      estimate_joint_tag_pose(obs, map_, cameras_, body_from(camera, *bundle, start->T_cam_bundle),
                              alternatives, settings_.joint);
  m.corners_used = joint.corners;
  if (!joint.converged) {
    m.verdict = AtmVerdict::kNotConverged;
    return;
  }
  m.T_world_body = joint.T_world_body;
  m.covariance = joint.covariance;
  m.has_covariance = joint.has_covariance;
  m.rms_px = joint.rms_px;
  // An ambiguous fix is rejected whatever its pose: no refinement for it.
  const bool ambiguous = joint.ambiguity_ratio < settings_.min_ambiguity_ratio;
  if (refiner_ && !ambiguous && (left_image != nullptr || right_image != nullptr)) {
    const PhotometricTagEstimate refined =
        refiner_->refine(obs, {left_image, right_image}, joint.T_world_body,
                         joint.has_covariance ? &joint.covariance : nullptr);
    if (refined.converged && refined.has_covariance) {
      m.T_world_body = refined.T_world_body;
      m.covariance = refined.covariance;
      m.photometric = true;
      m.pixels_used = refined.pixels;
      m.rms_dn = refined.rms_dn;
    }
  }
  m.ambiguity_ratio = joint.ambiguity_ratio;
  m.position_sigma_m = m.has_covariance ? std::sqrt(m.covariance.topLeftCorner<3, 3>().trace())
                                        : std::numeric_limits<double>::infinity();
  if (ambiguous) {
    m.verdict = AtmVerdict::kAmbiguous;
  } else if (m.position_sigma_m > settings_.max_position_sigma_m) {
    m.verdict = AtmVerdict::kUncertain;
  } else {
    m.verdict = AtmVerdict::kAccepted;
  }
}

}  // namespace fmc
