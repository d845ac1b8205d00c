#include "graph/svio/sliding_window_estimator.hpp"

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "factors/stereo_reprojection_factor.hpp"
#include "graph/solver/marginalization.hpp"
#include "graph/solver/tangent_jacobian.hpp"
#include "graph/svio/gyro_bias_alignment.hpp"

namespace fmc {

namespace {

constexpr double kNsToS = 1e-9;

FactorRecord make_record(const WindowFactorSettings& family, TimeNs stamp,
                         std::vector<double> measurement, std::vector<double> sqrt_information) {
  FactorRecord record;
  record.type = family.type;
  record.source = "svio";
  record.group = family.type;
  record.stamp = stamp;
  record.measurement = std::move(measurement);
  record.sqrt_information = std::move(sqrt_information);
  return record;
}

// A record's sqrt-information (row-major) from a 2x2 matrix.
std::vector<double> row_major(const Eigen::Matrix2d& m) {
  return {m(0, 0), m(0, 1), m(1, 0), m(1, 1)};
}

WindowFactorSettings read_family(const ConfigNode& entry, WindowFactorSettings base) {
  base.enabled = true;
  base.type = entry["type"].as<std::string>();
  if (const auto loss = entry.find("loss")) {
    loss->expect_map();
    YAML::Emitter out;
    out << YAML::Flow << loss->yaml();
    base.loss_yaml = out.c_str();
  }
  base.weight = entry.get_or("weight", base.weight);
  if (!(base.weight > 0.0)) entry["weight"].fail("must be positive");
  return base;
}

}  // namespace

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
                 "edge_noise_in_outlier_gate"});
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
    entry.expect_keys({"type", "camera", "loss", "weight"});
    const std::string type = entry["type"].as<std::string>();
    if (type == "marginalization_prior") {
      s.prior = read_family(entry, s.prior);
      continue;
    }
    const ConfigNode type_node = entry["type"];
    const FactorType& factor = *registries.factors.at(type, &type_node).value;
    const std::vector<StateKind> kinds = factor.state_kinds();
    using K = StateKind;
    if (kinds == std::vector<K>{K::kPose, K::kSpeedBias, K::kPose, K::kSpeedBias} &&
        factor.measurement_size() == 63) {
      s.imu = read_family(entry, s.imu);
    } else if (kinds == std::vector<K>{K::kPose, K::kPose, K::kInverseDepth} &&
               factor.measurement_size() == 18) {
      const std::string camera = entry["camera"].as<std::string>();
      if (camera == "left") {
        s.left = read_family(entry, s.left);
      } else if (camera == "right") {
        s.right = read_family(entry, s.right);
      } else {
        entry["camera"].fail("expected left or right");
      }
    } else if (kinds == std::vector<K>{K::kInverseDepth} && factor.measurement_size() == 18) {
      s.depth = read_family(entry, s.depth);
    } else {
      entry["type"].fail("'" + type +
                         "' does not tie the states of an IMU (pose, speed_bias, pose, "
                         "speed_bias), reprojection (pose, pose, inverse_depth) or stereo depth "
                         "(inverse_depth) factor");
    }
  }
  return s;
}

struct SlidingWindowEstimator::Frame {
  long id = 0;
  TimeNs t = 0;
  std::array<double, 7> pose{};
  std::array<double, 9> speed_bias{};
  std::optional<ImuPreintegrator> preintegration;  // from the previous frame of the window

  NavigationState state() const {
    NavigationState s;
    s.t = t;
    s.T_IR_imu = pose_from_parameters(pose.data());
    s.v_IR = Eigen::Map<const Eigen::Vector3d>(speed_bias.data());
    s.accel_bias = Eigen::Map<const Eigen::Vector3d>(speed_bias.data() + 3);
    s.gyro_bias = Eigen::Map<const Eigen::Vector3d>(speed_bias.data() + 6);
    return s;
  }
  void set(const NavigationState& s) {
    t = s.t;
    pose_to_parameters(s.T_IR_imu, pose.data());
    Eigen::Map<Eigen::Vector3d>(speed_bias.data()) = s.v_IR;
    Eigen::Map<Eigen::Vector3d>(speed_bias.data() + 3) = s.accel_bias;
    Eigen::Map<Eigen::Vector3d>(speed_bias.data() + 6) = s.gyro_bias;
  }
  Pose T_IR_imu() const { return pose_from_parameters(pose.data()); }
};

struct SlidingWindowEstimator::Landmark {
  struct Observation {
    std::optional<Eigen::Vector2d> left, right;  // undistorted normalized
    // Unitless sqrt-information shapes (TrackedFeature::*_noise_shape).
    Eigen::Matrix2d left_shape = Eigen::Matrix2d::Identity();
    Eigen::Matrix2d right_shape = Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d& shape(bool in_right) const {
      return in_right ? right_shape : left_shape;
    }
  };
  long anchor = 0;  // frame id
  Eigen::Vector2d bearing = Eigen::Vector2d::Zero();
  double inverse_depth = 0.0;
  // Where a window solve holds the inverse depth while it runs (null: in
  // inverse_depth itself); see solve_window.
  double* depth_block = nullptr;
  double* depth() { return depth_block != nullptr ? depth_block : &inverse_depth; }
  bool initialized = false;
  int outliers = 0;                          // observations removed so far
  std::map<long, Observation> observations;  // frame id -> observation

  // Observations that tie the landmark to a frame other than its anchor.
  int other_frames() const {
    int n = 0;
    for (const auto& [id, o] : observations) n += id != anchor && (o.left || o.right);
    return n;
  }
};

// One Ceres problem over window states. Costs, losses and manifolds stay
// owned outside Ceres (the costs by this object).
struct SlidingWindowEstimator::Problem {
  ceres::Problem problem;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  PoseManifold manifold;
  int landmarks = 0;

  static ceres::Problem::Options options() {
    ceres::Problem::Options o;
    o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return o;
  }
  Problem() : problem(options()) {}

  void add_frame(Frame* f, bool pose_constant, bool speed_bias_constant) {
    if (problem.HasParameterBlock(f->pose.data())) return;
    problem.AddParameterBlock(f->pose.data(), 7, &manifold);
    problem.AddParameterBlock(f->speed_bias.data(), 9);
    if (pose_constant) problem.SetParameterBlockConstant(f->pose.data());
    if (speed_bias_constant) problem.SetParameterBlockConstant(f->speed_bias.data());
  }
  void add(Term term) {
    problem.AddResidualBlock(term.cost.get(), const_cast<ceres::LossFunction*>(term.loss),
                             term.blocks);
    costs.push_back(std::move(term.cost));
  }
};

namespace {

std::unique_ptr<ceres::LossFunction> family_loss(const Registries& registries,
                                                 const WindowFactorSettings& family) {
  std::unique_ptr<ceres::LossFunction> base;
  if (!family.loss_yaml.empty()) {
    base = registries.create_loss(ConfigNode::parse(family.loss_yaml, family.type + " loss"));
  }
  if (family.weight == 1.0) return base;
  // ScaledLoss of a null loss is weight * s.
  return std::make_unique<ceres::ScaledLoss>(base.release(), family.weight, ceres::TAKE_OWNERSHIP);
}

// The prior keeps a pointer to the manifold of each pose it constrains.
const PoseManifold kPoseManifold;

// W [p - p0; 2 vec(q q0^-1)] (world-frame rotation error: tilt x, y; yaw z).
struct PosePriorResidual {
  PosePriorResidual(const Pose& T0, const Eigen::Vector3d& w_p, const Eigen::Vector3d& w_q)
      : T0_(T0), w_p_(w_p), w_q_(w_q) {}
  template <typename T>
  bool operator()(const T* pose, T* r) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
    const Eigen::Quaternion<T> dq = q * T0_.q.conjugate().cast<T>();
    for (int i = 0; i < 3; ++i) {
      r[i] = T(w_p_[i]) * (p[i] - T(T0_.p[i]));
      r[3 + i] = T(w_q_[i]) * T(2.0) * dq.vec()[i] * (dq.w() < T(0) ? T(-1) : T(1));
    }
    return true;
  }
  Pose T0_;
  Eigen::Vector3d w_p_, w_q_;
};

template <int N>
struct VectorPriorResidual {
  VectorPriorResidual(const Eigen::Matrix<double, N, 1>& x0, const Eigen::Matrix<double, N, 1>& w)
      : x0_(x0), w_(w) {}
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int i = 0; i < N; ++i) r[i] = T(w_[i]) * (x[i] - T(x0_[i]));
    return true;
  }
  Eigen::Matrix<double, N, 1> x0_, w_;
};

bool finite_state(const NavigationState& s) {
  return s.T_IR_imu.p.allFinite() && s.T_IR_imu.q.coeffs().allFinite() && s.v_IR.allFinite() &&
         s.accel_bias.allFinite() && s.gyro_bias.allFinite();
}

}  // namespace

SlidingWindowEstimator::SlidingWindowEstimator(SlidingWindowSettings settings,
                                               const Registries& registries, StereoRig rig,
                                               ImuNoiseParameters noise)
    : settings_(std::move(settings)),
      registries_(registries),
      rig_(rig),
      T_right_left_(rig.T_right_imu * rig.T_left_imu.inverse()),
      noise_(noise),
      monitor_(settings_.health) {
  // Fail at construction, not at the first solve, on an unknown type or loss.
  for (const WindowFactorSettings* f :
       {&settings_.imu, &settings_.left, &settings_.right, &settings_.depth}) {
    if (f->enabled) registries_.factors.at(f->type);
  }
  imu_loss_ = family_loss(registries_, settings_.imu);
  left_loss_ = family_loss(registries_, settings_.left);
  right_loss_ = family_loss(registries_, settings_.right);
  depth_loss_ = family_loss(registries_, settings_.depth);
  prior_loss_ = family_loss(registries_, settings_.prior);
}

SlidingWindowEstimator::~SlidingWindowEstimator() = default;

SlidingWindowEstimator::Frame* SlidingWindowEstimator::frame(long id) const {
  if (frames_.empty()) return nullptr;
  const long index = id - frames_.front()->id;
  // Ids grow by one per keyframe, so the window is contiguous in ids.
  if (index < 0 || index >= static_cast<long>(frames_.size())) return nullptr;
  return frames_[static_cast<std::size_t>(index)].get();
}

const NavigationState& SlidingWindowEstimator::last_keyframe_state() const {
  if (frames_.empty()) throw Error("sliding window: not started");
  return last_good_;
}

void SlidingWindowEstimator::start(const NavigationState& state, const FrameFeatures& features,
                                   const std::optional<StartPriorSettings>& prior) {
  frames_.clear();
  landmarks_.clear();
  prior_.reset();
  if (!restarting_) {
    first_start_ = state;
    last_healthy_ = healthy_propagated_ = state;
  }
  auto first = std::make_unique<Frame>();
  first->id = next_frame_id_++;
  first->set(state);
  frames_.push_back(std::move(first));
  add_observations(frames_.back().get(), features);
  initialize_landmarks(*frames_.back());
  last_good_ = state;
  ++statistics_.keyframes;
  if (settings_.prior.enabled) {
    // The start state as the first prior. Position and yaw are the gauge (IR
    // is defined by them); tilt and accelerometer bias are only separable
    // when the attitude changes, so without this a steady flight lets them
    // wander together. The prior carries the start's knowledge on through
    // every marginalisation.
    StartPriorSettings sp = prior.value_or(settings_.start_prior);
    if (restarting_) {
      // After a divergence velocity is not known this well; after a state
      // beyond its bounds the biases and the tilt are not either. A health
      // restart takes them from the last ok keyframe, which knew them.
      sp.velocity_mps = std::max(sp.velocity_mps, restart_velocity_sigma_);
      if (restart_implausible_) {
        sp.accel_bias = std::max(sp.accel_bias, 0.2);
        sp.gyro_bias = std::max(sp.gyro_bias, 0.01);
        sp.tilt_rad = std::max(sp.tilt_rad, 0.03);
      }
    }
    Frame& f = *frames_.back();
    auto pose_cost = std::make_unique<ceres::AutoDiffCostFunction<PosePriorResidual, 6, 7>>(
        new PosePriorResidual(
            state.T_IR_imu, Eigen::Vector3d::Constant(1.0 / sp.position_m),
            Eigen::Vector3d(1.0 / sp.tilt_rad, 1.0 / sp.tilt_rad, 1.0 / sp.yaw_rad)));
    Eigen::Matrix<double, 9, 1> sb0, w;
    sb0 << state.v_IR, state.accel_bias, state.gyro_bias;
    w << Eigen::Vector3d::Constant(1.0 / sp.velocity_mps),
        Eigen::Vector3d::Constant(1.0 / sp.accel_bias),
        Eigen::Vector3d::Constant(1.0 / sp.gyro_bias);
    auto sb_cost = std::make_unique<ceres::AutoDiffCostFunction<VectorPriorResidual<9>, 9, 9>>(
        new VectorPriorResidual<9>(sb0, w));
    const std::vector<MarginalizationTerm> terms = {
        {pose_cost.get(), nullptr, {f.pose.data()}},
        {sb_cost.get(), nullptr, {f.speed_bias.data()}}};
    const std::vector<MarginalizationBlock> blocks = {{f.pose.data(), 7, &kPoseManifold, false},
                                                      {f.speed_bias.data(), 9, nullptr, false}};
    prior_ = std::make_unique<MarginalizationPrior>(terms, blocks);
  }
}

NavigationState SlidingWindowEstimator::predict(const ImuPreintegrator& pre) const {
  return propagate(frames_.back()->state(), pre);
}

NavigationState SlidingWindowEstimator::propagate(const NavigationState& s,
                                                  const ImuPreintegrator& pre) const {
  const double dt = pre.dt();
  const Eigen::Vector3d g(0.0, 0.0, noise_.gravity);
  // First-order correction from the preintegration's biases to the keyframe's.
  const Eigen::Vector3d dba = s.accel_bias - pre.accel_bias(), dbg = s.gyro_bias - pre.gyro_bias();
  const Matrix15d& J = pre.jacobian();
  const Eigen::Vector3d dp = pre.delta_p() + J.block<3, 3>(0, 9) * dba + J.block<3, 3>(0, 12) * dbg;
  const Eigen::Vector3d dv = pre.delta_v() + J.block<3, 3>(6, 9) * dba + J.block<3, 3>(6, 12) * dbg;
  const Eigen::Quaterniond dq = pre.delta_q() * exp_so3(J.block<3, 3>(3, 12) * dbg);
  NavigationState out = s;
  out.t = s.t + static_cast<TimeNs>(std::llround(dt * 1e9));
  // Eq. 15 solved for state j.
  out.T_IR_imu.p = s.T_IR_imu.p + s.v_IR * dt - 0.5 * g * dt * dt + s.T_IR_imu.q * dp;
  out.v_IR = s.v_IR - g * dt + s.T_IR_imu.q * dv;
  out.T_IR_imu.q = (s.T_IR_imu.q * dq).normalized();
  return out;
}

std::optional<SlidingWindowEstimator::Term> SlidingWindowEstimator::imu_term(Frame* i,
                                                                             Frame* j) const {
  if (!settings_.imu.enabled || !j->preintegration || j->preintegration->size() < 2)
    return std::nullopt;
  FactorRecord record =
      make_record(settings_.imu, j->t, imu_preintegration_measurement(*j->preintegration),
                  imu_preintegration_sqrt_information(*j->preintegration));
  record.keys = {0, 1, 2, 3};
  Term term;
  term.cost = registries_.factors.at(settings_.imu.type).value->create_cost(record);
  term.loss = imu_loss_.get();
  term.blocks = {i->pose.data(), i->speed_bias.data(), j->pose.data(), j->speed_bias.data()};
  return term;
}

std::unique_ptr<ceres::CostFunction> SlidingWindowEstimator::visual_cost(
    const WindowFactorSettings& family, const Eigen::Vector2d& bearing,
    const Eigen::Vector2d& observed, const Eigen::Matrix2d& noise_shape, bool right,
    TimeNs stamp) const {
  const double focal = right ? rig_.right_focal_px : rig_.left_focal_px;
  FactorRecord record =
      make_record(family, stamp,
                  stereo_reprojection_measurement(bearing, observed, rig_.T_left_imu,
                                                  right ? rig_.T_right_imu : rig_.T_left_imu),
                  row_major((focal / settings_.pixel_sigma) * noise_shape));
  const FactorType& type = *registries_.factors.at(family.type).value;
  record.keys = std::vector<StateKey>(type.state_kinds().size(), 0);
  return type.create_cost(record);
}

namespace {

constexpr double kMinInverseDepth = 1e-3;  // 1 km

// Whether a term evaluates to finite residuals where the states are now. A
// reprojection whose point is behind the camera cannot; Ceres would fail the
// whole solve at its first evaluation.
bool evaluates_here(const ceres::CostFunction& cost, const std::vector<double*>& blocks) {
  std::vector<double> r(static_cast<std::size_t>(cost.num_residuals()));
  if (!cost.Evaluate(blocks.data(), r.data(), nullptr)) return false;
  for (const double v : r)
    if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

std::vector<SlidingWindowEstimator::Term> SlidingWindowEstimator::visual_terms(Landmark* l) {
  std::vector<Term> terms;
  Frame* anchor = frame(l->anchor);
  if (anchor == nullptr || !l->initialized) return terms;
  for (auto& [id, o] : l->observations) {
    Frame* f = frame(id);
    if (f == nullptr) continue;
    if (id == l->anchor) {
      if (o.right && settings_.depth.enabled) {
        Term t{visual_cost(settings_.depth, l->bearing, *o.right, o.right_shape, true, f->t),
               depth_loss_.get(),
               {l->depth()}};
        if (evaluates_here(*t.cost, t.blocks))
          terms.push_back(std::move(t));
        else
          ++statistics_.observations_unevaluable;
      }
      continue;
    }
    for (const bool right : {false, true}) {
      const auto& z = right ? o.right : o.left;
      const WindowFactorSettings& family = right ? settings_.right : settings_.left;
      if (!z || !family.enabled) continue;
      Term t{visual_cost(family, l->bearing, *z, o.shape(right), right, f->t),
             right ? right_loss_.get() : left_loss_.get(),
             {anchor->pose.data(), f->pose.data(), l->depth()}};
      if (!evaluates_here(*t.cost, t.blocks)) {
        ++statistics_.observations_unevaluable;
        continue;
      }
      terms.push_back(std::move(t));
    }
  }
  return terms;
}

void SlidingWindowEstimator::add_observations(Frame* f, const FrameFeatures& features) {
  for (const TrackedFeature& feature : features.features) {
    if (!feature.left_normalized && !feature.right_normalized) continue;
    if (rejected_features_.count(feature.id) != 0) continue;
    auto it = landmarks_.find(feature.id);
    if (it == landmarks_.end()) {
      // A landmark is anchored at its first left observation in a keyframe.
      if (!feature.left_normalized) continue;
      Landmark l;
      l.anchor = f->id;
      l.bearing = *feature.left_normalized;
      it = landmarks_.emplace(feature.id, std::move(l)).first;
      ++statistics_.landmarks_created;
    }
    Landmark::Observation& o = it->second.observations[f->id];
    o.left = feature.left_normalized;
    o.right = feature.right_normalized;
    o.left_shape = feature.left_noise_shape;
    o.right_shape = feature.right_noise_shape;
  }
}

double SlidingWindowEstimator::reprojection_error_px(const Eigen::Vector3d& p_IR, const Frame& f,
                                                     const Eigen::Vector2d& observed,
                                                     const Eigen::Matrix2d& noise_shape,
                                                     bool right) const {
  const Eigen::Vector3d p_cam =
      (right ? rig_.T_right_imu : rig_.T_left_imu) * (f.T_IR_imu().inverse() * p_IR);
  const double focal = right ? rig_.right_focal_px : rig_.left_focal_px;
  return p_cam.z() > 1e-3 ? focal * (noise_shape * (p_cam.head<2>() / p_cam.z() - observed)).norm()
                          : 1e9;
}

const Eigen::Matrix2d& SlidingWindowEstimator::gate_shape(const Eigen::Matrix2d& shape) const {
  static const Eigen::Matrix2d kIdentity = Eigen::Matrix2d::Identity();
  return settings_.edge_noise_in_outlier_gate ? shape : kIdentity;
}

int SlidingWindowEstimator::outlier_views(const Landmark& l) const {
  const Eigen::Vector3d p_IR = landmark_in_world(l);
  int n = 0;
  for (const auto& [id, o] : l.observations) {
    const Frame* f = frame(id);
    if (f == nullptr) continue;
    // The anchor's left observation is the landmark's bearing: exact.
    if (o.left && id != l.anchor)
      n += reprojection_error_px(p_IR, *f, *o.left, gate_shape(o.left_shape), false) >
           settings_.outlier_px;
    if (o.right)
      n += reprojection_error_px(p_IR, *f, *o.right, gate_shape(o.right_shape), true) >
           settings_.outlier_px;
  }
  return n;
}

Eigen::Vector3d SlidingWindowEstimator::landmark_in_world(const Landmark& l) const {
  const Frame* anchor = frame(l.anchor);
  const Eigen::Vector3d p_left = l.bearing.homogeneous() / l.inverse_depth;
  return anchor->T_IR_imu() * (rig_.T_left_imu.inverse() * p_left);
}

void SlidingWindowEstimator::initialize_landmarks(const Frame& newest) {
  const Pose T_imu_left = rig_.T_left_imu.inverse();
  for (auto& [id, l] : landmarks_) {
    if (l.initialized) continue;
    const Frame* anchor = frame(l.anchor);
    if (anchor == nullptr) continue;
    const Landmark::Observation& at_anchor = l.observations.at(l.anchor);
    std::optional<Eigen::Vector3d> p_left;
    if (at_anchor.right) {
      p_left =
          triangulate_stereo(l.bearing, *at_anchor.right, T_right_left_, settings_.triangulation);
      if (!p_left && settings_.far_point_disparity_px > 0.0) {
        // Beyond the baseline's reach when the right ray is the left one's
        // direction within noise: start at the far limit; the stereo depth
        // factor keeps the inverse depth near zero, the bearings hold rotation.
        const Eigen::Vector3d ray_right = T_right_left_.q * l.bearing.homogeneous();
        const double disparity_px =
            ray_right.z() > 0.0
                ? rig_.right_focal_px *
                      (ray_right.head<2>() / ray_right.z() - *at_anchor.right).norm()
                : 1e9;
        if (disparity_px < settings_.far_point_disparity_px) {
          p_left = Eigen::Vector3d(l.bearing.homogeneous()) * settings_.triangulation.max_depth_m;
          ++statistics_.far_landmarks;
        }
      }
    }
    if (!p_left && settings_.two_view_landmarks && newest.id != l.anchor) {
      // Two views: the anchor's left camera and the newest keyframe's cameras.
      const auto it = l.observations.find(newest.id);
      if (it != l.observations.end()) {
        const Pose T_IR_anchor_left = anchor->T_IR_imu() * T_imu_left;
        for (const bool right : {false, true}) {
          const auto& z = right ? it->second.right : it->second.left;
          if (!z || p_left) continue;
          const Pose T_IR_cam =
              newest.T_IR_imu() * (right ? rig_.T_right_imu : rig_.T_left_imu).inverse();
          if ((T_IR_cam.p - T_IR_anchor_left.p).norm() < settings_.two_view_min_baseline_m)
            continue;
          const Pose T_cam_anchor = T_IR_cam.inverse() * T_IR_anchor_left;
          const Eigen::Vector3d ray_anchor = T_cam_anchor.q * l.bearing.homogeneous();
          const double angle = std::acos(
              std::clamp(ray_anchor.normalized().dot(z->homogeneous().normalized()), -1.0, 1.0));
          if (angle < settings_.min_triangulation_angle_rad) continue;
          p_left = triangulate_stereo(l.bearing, *z, T_cam_anchor, settings_.triangulation);
        }
      }
    }
    if (p_left) {
      l.inverse_depth = 1.0 / p_left->z();
      l.initialized = true;
      // A depth that the landmark's other views contradict (a two-view angle
      // made by rotation error in a turn in place, a wrong stereo match) would
      // enter the solve with residuals of hundreds of pixels and drag the
      // window's velocity and biases (S-shaped sunny, the turn at 10 m:
      // 1 m/s and 0.4 m/s^2 in one solve). Such a landmark waits.
      if (settings_.validate_new_landmarks && outlier_views(l) >= settings_.max_landmark_outliers) {
        l.initialized = false;
        ++statistics_.initializations_refused;
      }
    }
  }
}

WindowFrameEstimate SlidingWindowEstimator::track(Frame* current, const FrameFeatures& features,
                                                  bool with_imu) {
  const auto t0 = std::chrono::steady_clock::now();
  Problem p;
  Frame* last = frames_.back().get();
  p.add_frame(last, true, true);
  p.add_frame(current, false, !with_imu);
  if (with_imu) {
    if (auto term = imu_term(last, current)) p.add(std::move(*term));
  }
  int used = 0;
  for (const TrackedFeature& feature : features.features) {
    const auto it = landmarks_.find(feature.id);
    if (it == landmarks_.end() || !it->second.initialized) continue;
    Landmark& l = it->second;
    Frame* anchor = frame(l.anchor);
    if (anchor == nullptr) continue;
    p.add_frame(anchor, true, true);
    bool any = false;
    for (const bool right : {false, true}) {
      const auto& z = right ? feature.right_normalized : feature.left_normalized;
      const WindowFactorSettings& family = right ? settings_.right : settings_.left;
      if (!z || !family.enabled) continue;
      Term t{visual_cost(family, l.bearing, *z,
                         right ? feature.right_noise_shape : feature.left_noise_shape, right,
                         current->t),
             right ? right_loss_.get() : left_loss_.get(),
             {anchor->pose.data(), current->pose.data(), &l.inverse_depth}};
      if (!evaluates_here(*t.cost, t.blocks)) {
        ++statistics_.observations_unevaluable;
        continue;
      }
      p.add(std::move(t));
      any = true;
    }
    if (any) {
      p.problem.SetParameterBlockConstant(&l.inverse_depth);
      ++used;
    }
  }
  WindowFrameEstimate estimate;
  estimate.landmarks_used = used;
  if (p.problem.NumResidualBlocks() > 0) {
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = settings_.tracking_iterations;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &p.problem, &summary);
    // Covariance of the pose given the window: (J^T J)^-1 over [pose, speed-bias].
    ceres::Problem::EvaluateOptions evaluate;
    evaluate.parameter_blocks = {current->pose.data(), current->speed_bias.data()};
    const std::optional<RowMajorSparse> jacobian = tangent_jacobian(p.problem, evaluate);
    if (jacobian && jacobian->cols() == 15) {
      const Eigen::MatrixXd J(*jacobian);
      const Eigen::Matrix<double, 15, 15> H = J.transpose() * J;
      const Eigen::LDLT<Eigen::Matrix<double, 15, 15>> ldlt(H);
      if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
        const Eigen::Matrix<double, 15, 15> cov =
            ldlt.solve(Eigen::Matrix<double, 15, 15>::Identity());
        if (cov.allFinite())
          estimate.covariance = rotation_vector_covariance(cov.topLeftCorner<6, 6>());
      }
    }
  }
  estimate.state = current->state();
  // The frame's observations at its solved pose, through the outlier gate.
  for (const TrackedFeature& feature : features.features) {
    const auto it = landmarks_.find(feature.id);
    if (it == landmarks_.end() || !it->second.initialized || frame(it->second.anchor) == nullptr)
      continue;
    const Eigen::Vector3d p_IR = landmark_in_world(it->second);
    for (const bool right : {false, true}) {
      const auto& z = right ? feature.right_normalized : feature.left_normalized;
      if (!z) continue;
      ++estimate.signals.frame.observations.checked;
      estimate.signals.frame.observations.rejected +=
          reprojection_error_px(p_IR, *current, *z, Eigen::Matrix2d::Identity(), right) >
          settings_.outlier_px;
    }
  }
  estimate.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return estimate;
}

void SlidingWindowEstimator::solve_window() {
  Problem p;
  for (std::size_t k = 0; k < frames_.size(); ++k) {
    // Without a prior the first pose fixes the gauge (position and yaw).
    p.add_frame(frames_[k].get(), k == 0 && !(prior_ && settings_.prior.enabled), false);
  }
  for (std::size_t k = 1; k < frames_.size(); ++k) {
    if (auto term = imu_term(frames_[k - 1].get(), frames_[k].get())) p.add(std::move(*term));
  }
  // Ceres orders the blocks of an elimination group by their addresses (a
  // std::set of pointers), and so the order of the Schur complement's sums.
  // The depths are solved in one array in landmark id order and each frame's
  // blocks form a group of their own, in window order: the same sums whatever
  // the heap's layout, which other threads' allocations (the tag detectors
  // beside SVIO) change from run to run.
  auto owned_ordering = std::make_unique<ceres::ParameterBlockOrdering>();
  std::vector<Landmark*> solved;
  for (auto& [id, l] : landmarks_) {
    if (l.initialized && l.other_frames() >= 1) solved.push_back(&l);
  }
  std::vector<double> depths(solved.size());
  for (std::size_t i = 0; i < solved.size(); ++i) {
    depths[i] = solved[i]->inverse_depth;
    solved[i]->depth_block = &depths[i];
  }
  // The solved depths go back to the landmarks on every way out.
  struct DepthStaging {
    const std::vector<Landmark*>& solved;
    const std::vector<double>& depths;
    ~DepthStaging() {
      for (std::size_t i = 0; i < solved.size(); ++i) {
        solved[i]->inverse_depth = depths[i];
        solved[i]->depth_block = nullptr;
      }
    }
  } const staging{solved, depths};
  int near = 0;
  for (Landmark* l : solved) {
    std::vector<Term> terms = visual_terms(l);
    bool ties_frames = false;
    for (const Term& t : terms) ties_frames |= t.blocks.size() > 1;
    if (!ties_frames) continue;
    for (Term& t : terms) p.add(std::move(t));
    // Inverse depth stays positive: a point may recede to 1 km, not behind.
    p.problem.SetParameterLowerBound(l->depth(), 0, kMinInverseDepth);
    owned_ordering->AddElementToGroup(l->depth(), 0);
    ++p.landmarks;
    near += 1.0 / l->inverse_depth < settings_.health.near_depth_m;
  }
  solve_signals_ = {};
  solve_signals_.window_landmarks = p.landmarks;
  solve_signals_.near_landmarks = near;
  if (prior_ && settings_.prior.enabled) {
    p.problem.AddResidualBlock(prior_.get(), prior_loss_.get(), prior_->kept());
  }
  if (p.problem.NumResidualBlocks() == 0) return;
  ceres::Solver::Options options;
  if (p.landmarks > 0) {
    int group = 1;
    for (const auto& f : frames_) {
      owned_ordering->AddElementToGroup(f->pose.data(), group++);
      owned_ordering->AddElementToGroup(f->speed_bias.data(), group++);
    }
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.linear_solver_ordering.reset(owned_ordering.release());
  } else {
    options.linear_solver_type = ceres::DENSE_QR;
  }
  options.max_num_iterations = settings_.max_iterations;
  options.max_solver_time_in_seconds = settings_.max_solver_time_s;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  const Pose oldest_before = frames_.front()->T_IR_imu();
  ceres::Solver::Summary summary;
  ceres::Solve(options, &p.problem, &summary);
  statistics_.solver_iterations += static_cast<long>(summary.iterations.size());
  if (prior_ && settings_.prior.enabled) hold_gauge(oldest_before);
  ++statistics_.window_solves;
  // Repropagate preintegrations whose biases moved far from their
  // linearisation point (first-order correction no longer good).
  for (std::size_t k = 1; k < frames_.size(); ++k) {
    auto& pre = frames_[k]->preintegration;
    if (!pre) continue;
    const NavigationState s = frames_[k - 1]->state();
    if ((s.accel_bias - pre->accel_bias()).norm() > 0.1 ||
        (s.gyro_bias - pre->gyro_bias()).norm() > 0.01)
      pre->repropagate(s.accel_bias, s.gyro_bias);
  }
}

void SlidingWindowEstimator::hold_gauge(const Pose& oldest_before) {
  // Position and yaw are unobservable in visual-inertial odometry: the solve
  // may move the whole window along them. Undo that motion (as VINS-Mono
  // does): the rotation about gravity closest to R_before R_after^T, and the
  // translation, that put the oldest keyframe back where it was.
  const Pose oldest_after = frames_.front()->T_IR_imu();
  const Eigen::Matrix3d D =
      oldest_before.q.toRotationMatrix() * oldest_after.q.toRotationMatrix().transpose();
  const double yaw = std::atan2(D(1, 0) - D(0, 1), D(0, 0) + D(1, 1));
  const Eigen::Quaterniond R_fix(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  for (const auto& f : frames_) {
    NavigationState s = f->state();
    s.T_IR_imu.p = R_fix * (s.T_IR_imu.p - oldest_after.p) + oldest_before.p;
    s.T_IR_imu.q = (R_fix * s.T_IR_imu.q).normalized();
    s.v_IR = R_fix * s.v_IR;
    f->set(s);
  }
}

void SlidingWindowEstimator::remove_outliers() {
  double squares = 0.0;  // of the errors in pixels, for the chi-square signal
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    if (!l.initialized) {
      ++it;
      continue;
    }
    const double depth = 1.0 / l.inverse_depth;
    // Far points stay (the solve bounds every depth at 1 km, kMinInverseDepth).
    const bool too_far =
        settings_.far_point_disparity_px <= 0.0 && depth > settings_.triangulation.max_depth_m;
    if (!(l.inverse_depth > 0.0) || depth < settings_.triangulation.min_depth_m || too_far) {
      it = landmarks_.erase(it);
      ++statistics_.outliers_removed;
      continue;
    }
    const Eigen::Vector3d p_IR = landmark_in_world(l);
    for (auto& [id, o] : l.observations) {
      const Frame* f = frame(id);
      if (f == nullptr) continue;
      for (const bool right : {false, true}) {
        auto& z = right ? o.right : o.left;
        if (!z || (!right && id == l.anchor)) continue;
        const double error_px =
            reprojection_error_px(p_IR, *f, *z, gate_shape(o.shape(right)), right);
        ++solve_signals_.observations.checked;
        const bool newest = f == frames_.back().get();
        solve_signals_.newest_observations.checked += newest;
        squares += std::min(error_px * error_px, 1e6);
        if (error_px > settings_.outlier_px) {
          ++solve_signals_.observations.rejected;
          solve_signals_.newest_observations.rejected += newest;
          z.reset();
          ++statistics_.outliers_removed;
          ++l.outliers;
        }
      }
    }
    if (l.outliers >= settings_.max_landmark_outliers) {
      // A point that keeps disagreeing moves (water, an occluding contour):
      // drop it and ignore its track from now on.
      rejected_features_.insert(it->first);
      if (rejected_features_.size() > 4096) rejected_features_.erase(rejected_features_.begin());
      it = landmarks_.erase(it);
      ++statistics_.landmarks_rejected;
      continue;
    }
    ++it;
  }
  if (solve_signals_.observations.checked > 0)
    solve_signals_.reprojection_chi2 =
        squares /
        (2.0 * settings_.pixel_sigma * settings_.pixel_sigma * solve_signals_.observations.checked);
}

void SlidingWindowEstimator::marginalize_oldest() {
  Frame* oldest = frames_.front().get();
  const bool use_prior = settings_.prior.enabled;
  if (use_prior) {
    std::vector<Term> terms;
    if (frames_.size() > 1) {
      if (auto term = imu_term(oldest, frames_[1].get())) terms.push_back(std::move(*term));
    }
    // Every block a term uses: frame states (the oldest frame's dropped) and
    // the inverse depths of its landmarks (dropped).
    struct BlockInfo {
      int size;
      bool pose, drop;
    };
    std::map<double*, BlockInfo> frame_blocks;
    for (const auto& f : frames_) {
      frame_blocks[f->pose.data()] = {7, true, f.get() == oldest};
      frame_blocks[f->speed_bias.data()] = {9, false, f.get() == oldest};
    }
    std::vector<MarginalizationBlock> blocks;
    std::map<double*, bool> listed;
    auto list = [&](double* values) {
      if (!listed.emplace(values, true).second) return;
      const auto it = frame_blocks.find(values);
      if (it == frame_blocks.end()) {
        blocks.push_back({values, 1, nullptr, true});
      } else {
        blocks.push_back(
            {values, it->second.size, it->second.pose ? &kPoseManifold : nullptr, it->second.drop});
      }
    };
    for (auto& [id, l] : landmarks_) {
      if (l.anchor != oldest->id || !l.initialized || l.other_frames() < 1) continue;
      for (Term& t : visual_terms(&l)) {
        // Only factors that can be evaluated at the estimate (point in front).
        std::vector<double> r(static_cast<std::size_t>(t.cost->num_residuals()));
        if (!t.cost->Evaluate(t.blocks.data(), r.data(), nullptr)) continue;
        terms.push_back(std::move(t));
      }
    }
    for (const Term& t : terms)
      for (double* b : t.blocks) list(b);
    std::vector<MarginalizationTerm> marginalization_terms;
    for (const Term& t : terms) marginalization_terms.push_back({t.cost.get(), t.loss, t.blocks});
    if (prior_) {
      marginalization_terms.push_back({prior_.get(), prior_loss_.get(), prior_->kept()});
      for (double* b : prior_->kept()) list(b);
    }
    bool keeps = false;
    for (const auto& b : blocks) keeps |= !b.drop;
    if (keeps && !marginalization_terms.empty()) {
      prior_ = std::make_unique<MarginalizationPrior>(marginalization_terms, blocks);
    } else {
      prior_.reset();
    }
    ++statistics_.marginalizations;
  }
  // Re-anchor the landmarks of the oldest keyframe in the next one that sees them.
  const Pose T_imu_left = rig_.T_left_imu.inverse();
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    std::optional<Eigen::Vector3d> p_IR;
    if (l.anchor == oldest->id && l.initialized) p_IR = landmark_in_world(l);
    l.observations.erase(oldest->id);
    if (l.anchor == oldest->id) {
      const auto next = std::find_if(l.observations.begin(), l.observations.end(),
                                     [](const auto& o) { return o.second.left.has_value(); });
      if (next == l.observations.end()) {
        it = landmarks_.erase(it);
        continue;
      }
      l.anchor = next->first;
      l.bearing = *next->second.left;
      l.initialized = false;
      if (p_IR) {
        const Pose T_IR_left = frame(l.anchor)->T_IR_imu() * T_imu_left;
        const Eigen::Vector3d p_left = T_IR_left.inverse() * *p_IR;
        if (p_left.z() > settings_.triangulation.min_depth_m) {
          l.inverse_depth = 1.0 / p_left.z();
          l.initialized = true;
        }
      }
    }
    if (l.observations.empty()) {
      it = landmarks_.erase(it);
      continue;
    }
    ++it;
  }
  frames_.pop_front();
  frames_.front()->preintegration.reset();
}

bool SlidingWindowEstimator::diverged(const NavigationState& s) const {
  return !finite_state(s) || s.v_IR.norm() > settings_.max_speed_mps ||
         s.accel_bias.norm() > settings_.max_accel_bias ||
         s.gyro_bias.norm() > settings_.max_gyro_bias;
}

void SlidingWindowEstimator::restart(const NavigationState& state, const FrameFeatures& features,
                                     bool implausible) {
  ++statistics_.reinitializations;
  --statistics_.keyframes;  // start() counts the restart's keyframe again
  restarting_ = true;
  restart_implausible_ = implausible;
  // Landmarks were rejected against the state now found wrong, the near ones
  // first (their errors grow fastest): their tracks are good again.
  rejected_features_.clear();
  start(state, features);
  restarting_ = false;
}

bool SlidingWindowEstimator::camera_frozen(const FrameFeatures& features) const {
  int same = 0;
  for (const TrackedFeature& f : features.features) {
    if (!f.left_normalized) continue;
    const auto it = previous_left_.find(f.id);
    if (it == previous_left_.end() || it->second != *f.left_normalized) return false;
    ++same;
  }
  return same >= kFrozenMinFeatures;
}

void SlidingWindowEstimator::remember_frame(const FrameFeatures& features) {
  previous_left_.clear();
  for (const TrackedFeature& f : features.features)
    if (f.left_normalized) previous_left_.emplace(f.id, *f.left_normalized);
}

namespace {

// |b1 - b0| in units of the spread a bias step between two solves `dt` apart
// may have: the random walk over dt and the start prior's spread (the bias
// is never known better than the estimate moves by new information).
double bias_step(const Eigen::Vector3d& b0, const Eigen::Vector3d& b1, double random_walk,
                 double dt, double prior_sigma) {
  return (b1 - b0).norm() / std::sqrt(random_walk * random_walk * dt + prior_sigma * prior_sigma);
}

}  // namespace

NavigationState SlidingWindowEstimator::restart_state(const NavigationState& predicted,
                                                      const ImuPreintegrator& since_keyframe,
                                                      TimeNs t) const {
  // IMU propagation through the gap: from the last healthy keyframe over the
  // keyframes since, at its biases; its gravity direction and biases are the
  // last the window held well. Without one, the last keyframe's prediction.
  NavigationState s = predicted;
  if (healthy_propagated_ && last_healthy_ &&
      ns_to_seconds(t - last_healthy_->t) <= settings_.health.max_propagation_s) {
    const NavigationState h = propagate(*healthy_propagated_, since_keyframe);
    if (finite_state(h) && h.v_IR.norm() < settings_.max_speed_mps) s = h;
  }
  if (!finite_state(s) || s.v_IR.norm() >= settings_.max_speed_mps) {
    // Carried forward at the last good velocity (or at rest).
    s = last_good_;
    const double since_good_s = ns_to_seconds(t - last_good_.t);
    if (last_good_.v_IR.norm() < 0.5 * settings_.max_speed_mps) {
      s.T_IR_imu.p += last_good_.v_IR * since_good_s;
    } else {
      s.v_IR.setZero();
    }
    if (predicted.T_IR_imu.q.coeffs().allFinite()) s.T_IR_imu.q = predicted.T_IR_imu.q;
  }
  s.t = t;
  const NavigationState& biases = last_healthy_ ? *last_healthy_ : last_good_;
  s.accel_bias = biases.accel_bias;
  s.gyro_bias = biases.gyro_bias;
  if (s.accel_bias.norm() > 0.5 * settings_.max_accel_bias ||
      s.gyro_bias.norm() > 0.5 * settings_.max_gyro_bias) {
    s.accel_bias = first_start_.accel_bias;
    s.gyro_bias = first_start_.gyro_bias;
  }
  return s;
}

WindowFrameEstimate SlidingWindowEstimator::add_frame(const FrameFeatures& features,
                                                      const ImuPreintegrator& since_keyframe,
                                                      const std::optional<Pose>& guess) {
  if (frames_.empty()) throw Error("sliding window: add_frame before start");
  // A camera that stopped delivering new images repeats the last one: real
  // images always differ by their sensor noise, so tracks that did not move
  // by a single bit are no measurement (the frame goes on with the IMU alone).
  const bool frozen = camera_frozen(features);
  remember_frame(features);
  FrameFeatures unfrozen;
  if (frozen) unfrozen.t = features.t, unfrozen.keyframe = features.keyframe;
  const FrameFeatures& seen = frozen ? unfrozen : features;
  auto current = std::make_unique<Frame>();
  current->preintegration = since_keyframe;
  NavigationState predicted = predict(since_keyframe);
  predicted.t = features.t;
  if (guess) predicted.T_IR_imu = *guess;
  current->set(predicted);
  WindowFrameEstimate estimate = track(current.get(), seen);
  statistics_.tracking_s += estimate.solve_time_s;
  FrameSignals& signals = estimate.signals.frame;
  signals.tracked_landmarks = estimate.landmarks_used;
  signals.camera_frozen = frozen;
  // With the IMU, most of the frame's observations off: whether vision alone
  // agrees with itself says which sensor is wrong.
  const bool mostly_off =
      signals.observations.checked >= settings_.health.min_checked_observations &&
      signals.observations.fraction() > settings_.health.max_outlier_fraction;
  std::optional<NavigationState> vision_only;
  if (settings_.health.enabled && mostly_off) {
    auto vision = std::make_unique<Frame>();
    vision->set(predicted);
    const WindowFrameEstimate v = track(vision.get(), seen, false);
    signals.vision_only_consistent =
        v.landmarks_used >= settings_.health.min_tracked_landmarks && finite_state(v.state) &&
        v.signals.frame.observations.fraction() <= settings_.health.degraded_outlier_fraction;
    if (signals.vision_only_consistent) {
      vision_only = v.state;
      // How far vision puts the frame from the IMU's state, against what the
      // last restart's velocity spread can account for since then (three
      // sigma): beyond it the IMU, not the restarted velocity, is wrong.
      signals.vision_disagreement_m = (v.state.T_IR_imu.p - estimate.state.T_IR_imu.p).norm();
      signals.restart_explains_m =
          last_restart_t_
              ? 3.0 * kRestartVelocitySigma * ns_to_seconds(features.t - *last_restart_t_)
              : 0.0;
    }
  }
  // The velocity against the IMU's prediction: the preintegration's velocity
  // spread (rotation-invariant trace) and the keyframe's own, taken as the
  // start prior's.
  signals.velocity_innovation_mps = (estimate.state.v_IR - predicted.v_IR).norm();
  const double keyframe_v = settings_.start_prior.velocity_mps;
  signals.velocity_innovation_sigma = std::sqrt(
      since_keyframe.covariance().block<3, 3>(6, 6).trace() / 3.0 + keyframe_v * keyframe_v);
  const bool keyframe = features.keyframe || (features.t - frames_.back()->t) * kNsToS >
                                                 settings_.max_keyframe_interval_s;
  if (keyframe && !diverged(estimate.state)) {
    const auto t0 = std::chrono::steady_clock::now();
    const NavigationState previous = frames_.back()->state();
    current->id = next_frame_id_++;
    frames_.push_back(std::move(current));
    ++statistics_.keyframes;
    add_observations(frames_.back().get(), seen);
    initialize_landmarks(*frames_.back());
    solve_window();
    remove_outliers();
    const auto t1 = std::chrono::steady_clock::now();
    statistics_.window_solve_s += std::chrono::duration<double>(t1 - t0).count();
    // The biases' step against the previous keyframe's estimate.
    const NavigationState solved = frames_.back()->state();
    const double dt = ns_to_seconds(solved.t - previous.t);
    solve_signals_.accel_bias_step =
        bias_step(previous.accel_bias, solved.accel_bias, noise_.accel_random_walk, dt,
                  settings_.start_prior.accel_bias);
    solve_signals_.gyro_bias_step =
        bias_step(previous.gyro_bias, solved.gyro_bias, noise_.gyro_random_walk, dt,
                  settings_.start_prior.gyro_bias);
    estimate.signals.solve = solve_signals_;
    if (static_cast<int>(frames_.size()) > settings_.keyframes) marginalize_oldest();
    statistics_.marginalization_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    estimate.state = frames_.back()->state();
    estimate.keyframe = true;
    estimate.solve_time_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const bool implausible = diverged(estimate.state);
  estimate.verdict = implausible
                         ? SvioHealthVerdict{SvioHealth::kDiverged, "state beyond its bounds"}
                         : monitor_.judge(estimate.signals);
  if (estimate.verdict.health == SvioHealth::kDiverged || estimate.verdict.rebuild) {
    // Restart (or rebuild) at this frame (graph/svio/svio_health.hpp): the IR
    // frame and the trajectory so far are kept; the new window's prior on
    // velocity is wide (it re-estimates it), on tilt and biases too when the
    // state had left its bounds.
    NavigationState from = restart_state(predicted, since_keyframe, features.t);
    if (estimate.verdict.imu_suspect && vision_only) {
      // Vision agrees with itself but not with the IMU (a spike, a knock):
      // the pose comes from the landmarks alone, the velocity from before
      // the disagreement.
      from.T_IR_imu = vision_only->T_IR_imu;
      from.v_IR = last_good_.v_IR;
    }
    // A restart's velocity is not known better than kRestartVelocitySigma; a
    // rebuild's (the state is not known wrong) is the last ok keyframe's
    // spread grown by the accelerometer-bias spread over the time since.
    restart_velocity_sigma_ = kRestartVelocitySigma;
    if (estimate.verdict.rebuild && last_healthy_) {
      const StartPriorSettings& sp = settings_.start_prior;
      restart_velocity_sigma_ =
          std::min(kRestartVelocitySigma,
                   sp.velocity_mps + sp.accel_bias * ns_to_seconds(features.t - last_healthy_->t));
    }
    statistics_.health_restarts += !implausible && !estimate.verdict.rebuild;
    statistics_.rebuilds += estimate.verdict.rebuild;
    restart(from, seen, implausible);
    monitor_.reset();
    last_restart_t_ = features.t;
    estimate.state = from;
    estimate.keyframe = true;
    estimate.reinitialized = !estimate.verdict.rebuild;
    estimate.rebuilt = estimate.verdict.rebuild;
  }
  if (estimate.keyframe) {
    last_good_ = frames_.back()->state();
    if (estimate.verdict.health == SvioHealth::kOk || estimate.reinitialized || estimate.rebuilt) {
      // A restart's state is the best there is; it is also where the next
      // restart's propagation begins.
      last_healthy_ = last_good_;
      healthy_propagated_ = last_good_;
    } else if (healthy_propagated_ && frames_.back()->preintegration) {
      healthy_propagated_ = propagate(*healthy_propagated_, *frames_.back()->preintegration);
    }
  }
  return estimate;
}

WindowFrameEstimate SlidingWindowEstimator::restart_after_imu_gap(const FrameFeatures& features,
                                                                  double gap_s) {
  if (frames_.empty()) throw Error("sliding window: restart_after_imu_gap before start");
  remember_frame(features);
  NavigationState guess = frames_.back()->state();
  guess.t = features.t;
  auto vision = std::make_unique<Frame>();
  vision->set(guess);
  WindowFrameEstimate estimate = track(vision.get(), features, false);
  statistics_.tracking_s += estimate.solve_time_s;
  const bool placed =
      estimate.landmarks_used >= settings_.health.min_tracked_landmarks &&
      finite_state(estimate.state) &&
      estimate.signals.frame.observations.fraction() <= settings_.health.degraded_outlier_fraction;
  NavigationState from = last_healthy_.value_or(last_good_);
  from.t = features.t;
  from.T_IR_imu = placed ? estimate.state.T_IR_imu : guess.T_IR_imu;
  from.v_IR = last_good_.v_IR;
  restart_velocity_sigma_ = kRestartVelocitySigma;
  ++statistics_.health_restarts;
  // Unplaced, the attitude is the last keyframe's: tilt and biases get the
  // wide priors of a state beyond its bounds.
  restart(from, features, !placed);
  monitor_.reset();
  last_restart_t_ = features.t;
  char reason[96];
  std::snprintf(reason, sizeof reason, "IMU gap of %.2f s%s", gap_s,
                placed ? "" : " (vision lost too: pose held)");
  estimate.verdict = SvioHealthVerdict{SvioHealth::kDiverged, reason};
  estimate.state = from;
  estimate.keyframe = true;
  estimate.reinitialized = true;
  estimate.rebuilt = false;
  last_good_ = frames_.back()->state();
  last_healthy_ = healthy_propagated_ = last_good_;
  return estimate;
}

bool SlidingWindowEstimator::refine_gyro_bias(const std::vector<Eigen::Quaterniond>& q_vision) {
  if (frames_.size() < 3 || q_vision.size() + 1 != frames_.size()) return false;
  std::vector<ImuPreintegrator> preintegrations;
  for (std::size_t k = 1; k < frames_.size(); ++k) {
    if (!frames_[k]->preintegration) return false;
    preintegrations.push_back(*frames_[k]->preintegration);
  }
  const GyroBiasAlignment alignment = align_gyro_bias(&preintegrations, q_vision);
  if (!alignment.observable || !alignment.gyro_bias.allFinite()) return false;
  for (std::size_t k = 0; k < frames_.size(); ++k) {
    Eigen::Map<Eigen::Vector3d>(frames_[k]->speed_bias.data() + 6) = alignment.gyro_bias;
    if (k > 0) frames_[k]->preintegration = preintegrations[k - 1];
  }
  last_good_ = frames_.back()->state();
  return true;
}

std::vector<std::pair<long, Eigen::Vector3d>> SlidingWindowEstimator::landmark_points() const {
  std::vector<std::pair<long, Eigen::Vector3d>> out;
  for (const auto& [id, l] : landmarks_) {
    if (l.initialized && frame(l.anchor) != nullptr) out.emplace_back(id, landmark_in_world(l));
  }
  return out;
}

std::vector<WindowLandmark> SlidingWindowEstimator::window_landmarks() const {
  static const Eigen::Matrix2d kPlainPixels = Eigen::Matrix2d::Identity();
  std::vector<WindowLandmark> out;
  for (const auto& [id, l] : landmarks_) {
    const Frame* anchor = frame(l.anchor);
    if (!l.initialized || anchor == nullptr) continue;
    WindowLandmark w;
    w.id = id;
    w.anchor_t = anchor->t;
    w.bearing = l.bearing;
    w.depth_m = 1.0 / l.inverse_depth;
    w.p_IR = landmark_in_world(l);
    double squares = 0.0;
    int views = 0;
    for (const auto& [frame_id, o] : l.observations) {
      const Frame* f = frame(frame_id);
      if (f == nullptr) continue;
      w.other_frames += frame_id != l.anchor && (o.left || o.right);
      for (const bool right : {false, true}) {
        const auto& observed = right ? o.right : o.left;
        if (!observed || (!right && frame_id == l.anchor)) continue;  // the bearing itself
        const double e = reprojection_error_px(w.p_IR, *f, *observed, kPlainPixels, right);
        squares += e * e;
        ++views;
        w.right_views += right;
      }
    }
    w.rms_px = views > 0 ? std::sqrt(squares / views) : 0.0;
    out.push_back(w);
  }
  return out;
}

}  // namespace fmc
