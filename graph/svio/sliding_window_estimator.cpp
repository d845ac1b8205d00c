#include "graph/svio/sliding_window_estimator.hpp"

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>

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
#include "graph/svio/sliding_window_internals.hpp"

namespace fmc {

using window_internal::evaluates_here;
using window_internal::finite_state;
using window_internal::make_record;

namespace {

constexpr double kNsToS = 1e-9;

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

// |b1 - b0| in units of the spread a bias step between two solves `dt` apart
// may have: the random walk over dt and the start prior's spread (the bias
// is never known better than the estimate moves by new information).
double bias_step(const Eigen::Vector3d& b0, const Eigen::Vector3d& b1, double random_walk,
                 double dt, double prior_sigma) {
  return (b1 - b0).norm() / std::sqrt(random_walk * random_walk * dt + prior_sigma * prior_sigma);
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
  for (const WindowMeasurementFactorSettings& m : settings_.measurement_factors) {
    measurement_types_.push_back(registries_.factors.at(m.type).value);
    measurement_losses_.push_back(
        family_loss(registries_, WindowFactorSettings{true, m.type, m.loss_yaml, m.weight}));
  }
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
  prior_kept_.clear();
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
    const std::vector<MarginalizationBlock> blocks = {
        {f.pose.data(), StateKind::kPose, false},
        {f.speed_bias.data(), StateKind::kSpeedBias, false}};
    set_prior(marginalize(terms, blocks), f.t);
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
  FactorRecord record = make_record(settings_.imu, j->t,
                                    ImuPreintegrationMeasurement::of(*j->preintegration).encode(),
                                    imu_preintegration_sqrt_information(*j->preintegration));
  record.keys = {0, 1, 2, 3};
  Term term;
  term.cost = registries_.factors.at(settings_.imu.type).value->create_cost(record);
  term.loss = imu_loss_.get();
  term.blocks = {i->pose.data(), i->speed_bias.data(), j->pose.data(), j->speed_bias.data()};
  return term;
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

// One frame's whole path through the window, in the order it runs (the
// motion-only solve, the keyframe decision, the window solve, the health
// verdict and its restart or rebuild): the steps share the frame's estimate,
// which is why this function is longer than the others.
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

}  // namespace fmc
