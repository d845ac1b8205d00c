// svio.window: the sliding window's settings and its factor families.
#include "core/error.hpp"
#include "graph/solver/factor_group_spec.hpp"
#include "graph/svio/sliding_window_estimator.hpp"

namespace fmc {

namespace {

// A window family's weight: a number or a fixed policy. Adaptive and
// covariance policies need the fusion's group diagnostics or measurement
// covariances, which the window does not compute.
double window_weight(const ConfigNode& entry, const WeightPolicy* policy, double fallback) {
  if (policy == nullptr) return fallback;
  if (policy->wants_diagnostics() || policy->uses_measurement_covariance())
    entry["weight"].fail(
        "the window takes fixed weights (W or {policy: fixed, value: W}); adaptive and "
        "covariance policies are for fusion.factors");
  if (!(policy->weight() > 0.0)) entry["weight"].fail("must be positive");
  return policy->weight();
}

WindowFactorSettings read_family(const ConfigNode& entry, const FactorGroupSpec& spec,
                                 WindowFactorSettings base) {
  if (!spec.source.empty())
    entry["source"].fail(
        "the window's own factors take their measurements from the images "
        "and the IMU; 'source' is for factors on a keyframe's states");
  base.enabled = true;
  base.type = spec.type;
  if (spec.loss_given) base.loss_yaml = spec.loss_yaml;
  base.weight = window_weight(entry, spec.policy.get(), base.weight);
  return base;
}

// A factor on one keyframe's states ([pose], [speed_bias] or [pose,
// speed_bias]) fed by a measurement source.
WindowMeasurementFactorSettings read_measurement_family(const ConfigNode& entry,
                                                        FactorGroupSpec spec) {
  if (window_factor_role(*spec.factor) != WindowFactorRole::kKeyframeMeasurement)
    entry["type"].fail("'" + spec.type +
                       "' with a source must tie one keyframe's states (pose, speed_bias, or "
                       "pose then speed_bias), then any window states (Euclidean kinds of "
                       "neither a keyframe nor a landmark)");
  WindowMeasurementFactorSettings m;
  m.group = spec.group;
  m.type = spec.type;
  m.source = spec.source;
  m.loss_yaml = spec.loss_yaml;
  m.weight = window_weight(entry, spec.policy.get(), m.weight);
  m.sigma = std::move(spec.sigma);
  m.max_time_difference_s = entry.get_or("max_time_difference_s", m.max_time_difference_s);
  if (!(m.max_time_difference_s > 0.0))
    entry["max_time_difference_s"].fail("must be positive (seconds)");
  return m;
}

}  // namespace

WindowFactorRole window_factor_role(const FactorType& type) {
  if (type.variable_arity()) return WindowFactorRole::kPrior;
  const std::vector<StateKind> kinds = type.state_kinds();
  using K = StateKind;
  const int size = type.measurement_size();
  if (kinds == std::vector<K>{K::kPose, K::kSpeedBias, K::kPose, K::kSpeedBias} && size == 63)
    return WindowFactorRole::kImu;
  if (kinds == std::vector<K>{K::kPose, K::kPose, K::kInverseDepth} && size == 18)
    return WindowFactorRole::kReprojection;
  if (kinds == std::vector<K>{K::kInverseDepth} && size == 18)
    return WindowFactorRole::kStereoDepth;
  // One keyframe's states ([pose], [speed_bias] or [pose, speed_bias]), then
  // any window states (Euclidean kinds of no keyframe or landmark).
  std::size_t keyframe = 0;
  if (keyframe < kinds.size() && kinds[keyframe] == K::kPose) ++keyframe;
  if (keyframe < kinds.size() && kinds[keyframe] == K::kSpeedBias) ++keyframe;
  if (keyframe == 0) return WindowFactorRole::kNone;
  for (std::size_t k = keyframe; k < kinds.size(); ++k) {
    if (!is_shared_state_kind(kinds[k])) return WindowFactorRole::kNone;
  }
  return WindowFactorRole::kKeyframeMeasurement;
}

TagGateSettings read_tag_gate_settings(const ConfigNode& n) {
  n.expect_keys({"enabled", "quantile", "drift_fraction", "min_drift_m"});
  TagGateSettings g;
  g.enabled = n.get_or("enabled", g.enabled);
  g.quantile = n.get_or("quantile", g.quantile);
  if (!(g.quantile > 0.5 && g.quantile < 1.0)) n["quantile"].fail("must be in (0.5, 1)");
  g.drift_fraction = n.get_or("drift_fraction", g.drift_fraction);
  if (!(g.drift_fraction >= 0.0 && g.drift_fraction <= 1.0))
    n["drift_fraction"].fail("must be in [0, 1] (of the path since the last tags)");
  g.min_drift_m = n.get_or("min_drift_m", g.min_drift_m);
  if (!(g.min_drift_m >= 0.0 && std::isfinite(g.min_drift_m)))
    n["min_drift_m"].fail("must be a distance of 0 m or more");
  return g;
}

SlidingWindowSettings read_sliding_window_settings(const ConfigNode& n,
                                                   const Registries& registries) {
  n.expect_keys({"keyframes",
                 "pixel_sigma",
                 "outlier_px",
                 "max_landmark_outliers",
                 "max_keyframe_interval_s",
                 "max_iterations",
                 "max_solver_time_s",
                 "tracking_iterations",
                 "factors",
                 "max_speed_mps",
                 "max_accel_bias",
                 "max_gyro_bias",
                 "start_prior",
                 "far_point_disparity_px",
                 "max_depth_m",
                 "min_triangulation_angle_rad",
                 "two_view_landmarks",
                 "two_view_min_baseline_m",
                 "validate_new_landmarks",
                 "edge_noise_in_outlier_gate",
                 "tag_gate"});
  SlidingWindowSettings s;
  s.keyframes = n.get_or("keyframes", s.keyframes);
  if (s.keyframes < 2) n["keyframes"].fail("must be at least 2");
  s.pixel_sigma = n.get_or("pixel_sigma", s.pixel_sigma);
  if (!(s.pixel_sigma > 0.0 && s.pixel_sigma <= 100.0))
    n["pixel_sigma"].fail("must be in (0, 100] (pixels)");
  s.outlier_px = n.get_or("outlier_px", s.outlier_px);
  if (!(s.outlier_px > 0.0)) n["outlier_px"].fail("must be positive");
  s.max_landmark_outliers = n.get_or("max_landmark_outliers", s.max_landmark_outliers);
  if (s.max_landmark_outliers < 1) n["max_landmark_outliers"].fail("must be at least 1");
  s.max_keyframe_interval_s = n.get_or("max_keyframe_interval_s", s.max_keyframe_interval_s);
  s.max_iterations = n.get_or("max_iterations", s.max_iterations);
  if (s.max_iterations < 1) n["max_iterations"].fail("must be at least 1");
  s.max_solver_time_s = n.get_or("max_solver_time_s", s.max_solver_time_s);
  if (!(s.max_solver_time_s > 0.0))
    n["max_solver_time_s"].fail("must be positive (seconds; 0 never solves the window)");
  s.tracking_iterations = n.get_or("tracking_iterations", s.tracking_iterations);
  s.min_triangulation_angle_rad =
      n.get_or("min_triangulation_angle_rad", s.min_triangulation_angle_rad);
  if (!(s.min_triangulation_angle_rad > 0.0))
    n["min_triangulation_angle_rad"].fail("must be positive");
  s.two_view_landmarks = n.get_or("two_view_landmarks", s.two_view_landmarks);
  s.two_view_min_baseline_m = n.get_or("two_view_min_baseline_m", s.two_view_min_baseline_m);
  if (s.two_view_min_baseline_m < 0.0) n["two_view_min_baseline_m"].fail("must not be negative");
  s.validate_new_landmarks = n.get_or("validate_new_landmarks", s.validate_new_landmarks);
  s.edge_noise_in_outlier_gate =
      n.get_or("edge_noise_in_outlier_gate", s.edge_noise_in_outlier_gate);
  s.max_speed_mps = n.get_or("max_speed_mps", s.max_speed_mps);
  s.max_accel_bias = n.get_or("max_accel_bias", s.max_accel_bias);
  s.max_gyro_bias = n.get_or("max_gyro_bias", s.max_gyro_bias);
  s.far_point_disparity_px = n.get_or("far_point_disparity_px", s.far_point_disparity_px);
  if (s.far_point_disparity_px < 0.0) n["far_point_disparity_px"].fail("must not be negative");
  s.triangulation.max_depth_m = n.get_or("max_depth_m", s.triangulation.max_depth_m);
  if (!(s.triangulation.max_depth_m > s.triangulation.min_depth_m))
    n["max_depth_m"].fail("must exceed the minimum depth");
  if (const auto gate = n.find("tag_gate")) s.tag_gate = read_tag_gate_settings(*gate);
  if (const auto sp = n.find("start_prior")) {
    sp->expect_keys(
        {"position_m", "yaw_rad", "tilt_rad", "velocity_mps", "accel_bias", "gyro_bias"});
    StartPriorSettings& p = s.start_prior;
    for (auto [key, value] : {std::pair<const char*, double*>{"position_m", &p.position_m},
                              {"yaw_rad", &p.yaw_rad},
                              {"tilt_rad", &p.tilt_rad},
                              {"velocity_mps", &p.velocity_mps},
                              {"accel_bias", &p.accel_bias},
                              {"gyro_bias", &p.gyro_bias}}) {
      *value = sp->get_or(key, *value);
      if (!(*value > 0.0)) (*sp)[key].fail("must be positive (a standard deviation)");
    }
  }
  const auto factors = n.find("factors");
  if (!factors) return s;
  // A listed factor is on, an unlisted one off. The role of an entry follows
  // from its type's states, so a plugin type can stand in for a built-in one.
  s.imu.enabled = s.left.enabled = s.right.enabled = s.depth.enabled = s.prior.enabled = false;
  for (const ConfigNode& entry : factors->elements()) {
    entry.expect_map();
    const std::string type = entry["type"].as<std::string>();
    FactorGroupSpec spec =
        read_factor_group(entry, registries, {"camera", "max_time_difference_s"});
    const WindowFactorRole role = window_factor_role(*spec.factor);
    const bool imu_role = role == WindowFactorRole::kImu;
    const bool reprojection_role = role == WindowFactorRole::kReprojection;
    const bool depth_role = role == WindowFactorRole::kStereoDepth;
    const bool prior_role = role == WindowFactorRole::kPrior;
    if (!spec.source.empty() && !imu_role && !reprojection_role && !depth_role && !prior_role) {
      if (entry.find("camera")) entry["camera"].fail("is for reprojection factors only");
      for (const auto& other : s.measurement_factors)
        if (other.group == spec.group)
          entry.fail("two factors share the group name '" + spec.group +
                     "'; give one a distinct 'name'");
      s.measurement_factors.push_back(read_measurement_family(entry, std::move(spec)));
      continue;
    }
    if (entry.find("max_time_difference_s"))
      entry["max_time_difference_s"].fail("is for factors with a source only");
    if (entry.find("sigma"))
      entry["sigma"].fail(
          "the window's own factors take their noise from svio.window.pixel_sigma and the IMU's "
          "noise densities");
    if (imu_role) {
      if (entry.find("camera")) entry["camera"].fail("is for reprojection factors only");
      s.imu = read_family(entry, spec, s.imu);
    } else if (reprojection_role) {
      const std::string camera = entry["camera"].as<std::string>();
      if (camera == "left") {
        s.left = read_family(entry, spec, s.left);
      } else if (camera == "right") {
        s.right = read_family(entry, spec, s.right);
      } else {
        entry["camera"].fail("expected left or right");
      }
    } else if (depth_role) {
      if (entry.find("camera")) entry["camera"].fail("is for reprojection factors only");
      s.depth = read_family(entry, spec, s.depth);
    } else if (prior_role) {
      if (entry.find("camera")) entry["camera"].fail("is for reprojection factors only");
      s.prior = read_family(entry, spec, s.prior);
    } else {
      entry["type"].fail("'" + type +
                         "' does not tie the states of an IMU (pose, speed_bias, pose, "
                         "speed_bias), reprojection (pose, pose, inverse_depth), stereo depth "
                         "(inverse_depth) or marginalisation prior (any states) factor; a factor "
                         "on one keyframe's states takes a 'source' of its measurements");
    }
  }
  return s;
}

}  // namespace fmc
