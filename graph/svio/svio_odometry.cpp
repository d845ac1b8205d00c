#include "graph/svio/svio_odometry.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "core/so3.hpp"
#include "factors/anchored_bundle_tag_factor.hpp"
#include "frontends/pnp.hpp"

namespace fmc {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

StereoRig make_rig(const CameraChain& cameras) {
  if (cameras.cameras.size() < 2) throw ConfigError("SVIO needs a stereo camchain (cam0, cam1)");
  StereoRig rig;
  rig.T_left_imu = cameras.cameras[0].T_cam_imu;
  rig.T_right_imu = cameras.cameras[1].T_cam_imu;
  rig.left_focal_px = cameras.cameras[0].intrinsics[0];
  rig.right_focal_px = cameras.cameras[1].intrinsics[0];
  return rig;
}

ImuNoiseParameters scaled_noise(ImuNoiseParameters n, const SvioSettings::ImuNoiseScale& scale) {
  n.gyro_noise_density *= scale.gyro_noise;
  n.accel_noise_density *= scale.accel_noise;
  n.gyro_random_walk *= scale.gyro_random_walk;
  n.accel_random_walk *= scale.accel_random_walk;
  return n;
}

}  // namespace

SvioSettings read_svio_settings(const ConfigNode& n, const Registries& registries,
                                unsigned long long seed) {
  n.expect_keys({"frontend", "window", "initialization", "imu_noise_scale", "imu_spikes",
                 "pnp_frames", "pnp_threshold_px", "health"});
  SvioSettings s;
  s.seed = seed;
  if (const auto f = n.find("frontend")) s.frontend = read_klt_tracker_settings(*f);
  if (const auto w = n.find("window")) s.window = read_sliding_window_settings(*w, registries);
  if (const auto h = n.find("health")) s.window.health = read_svio_health_settings(*h);
  if (const auto i = n.find("initialization")) {
    s.initialization = read_stationary_init_settings(*i);
    if (const auto d = i->find("dynamic"))
      s.dynamic_initialization = read_dynamic_init_settings(*d);
    const std::string mode = i->get_or<std::string>("mode", "auto");
    if (mode == "stationary")
      s.start_mode = SvioSettings::StartMode::kStationary;
    else if (mode == "dynamic")
      s.start_mode = SvioSettings::StartMode::kDynamic;
    else if (mode == "auto")
      s.start_mode = SvioSettings::StartMode::kAuto;
    else
      (*i)["mode"].fail("must be stationary, dynamic or auto, not '" + mode + "'");
  }
  if (const auto spikes = n.find("imu_spikes")) s.imu_spikes = read_imu_spike_settings(*spikes);
  if (const auto k = n.find("imu_noise_scale")) {
    k->expect_keys({"gyro_noise", "accel_noise", "gyro_random_walk", "accel_random_walk"});
    auto& scale = s.imu_noise_scale;
    for (auto [key, value] :
         {std::pair{"gyro_noise", &scale.gyro_noise}, std::pair{"accel_noise", &scale.accel_noise},
          std::pair{"gyro_random_walk", &scale.gyro_random_walk},
          std::pair{"accel_random_walk", &scale.accel_random_walk}}) {
      *value = k->get_or(key, *value);
      if (!(*value > 0.0)) (*k)[key].fail("must be positive");
    }
  }
  s.pnp_frames = n.get_or("pnp_frames", s.pnp_frames);
  if (s.pnp_frames < 0) n["pnp_frames"].fail("must be 0 or more");
  s.pnp_threshold_px = n.get_or("pnp_threshold_px", s.pnp_threshold_px);
  if (!(s.pnp_threshold_px > 0.0)) n["pnp_threshold_px"].fail("must be positive");
  return s;
}

SvioOdometry::SvioOdometry(SvioSettings settings, const CameraChain& cameras,
                           const ImuCalibration& imu, const Registries& registries)
    : settings_(std::move(settings)),
      left_model_(cameras.cameras.at(0)),
      right_model_(cameras.cameras.size() > 1 ? cameras.cameras[1] : cameras.cameras.at(0)),
      rig_(make_rig(cameras)),
      noise_(scaled_noise(imu_noise_from_kalibr(imu, settings_.initialization.gravity),
                          settings_.imu_noise_scale)),
      timeshift_ns_(
          static_cast<TimeNs>(std::llround(cameras.cameras[0].timeshift_cam_imu_s * 1e9))),
      tracker_(settings_.frontend, left_model_, right_model_,
               cameras.cameras.size() > 1
                   ? std::optional<Pose>(cameras.cameras[1].T_cam_imu *
                                         cameras.cameras[0].T_cam_imu.inverse())
                   : std::nullopt),
      initializer_(settings_.initialization),
      dynamic_initializer_(settings_.dynamic_initialization, rig_, settings_.window.triangulation,
                           noise_, settings_.seed),
      window_(settings_.window, registries, rig_, noise_),
      spike_filter_(settings_.imu_spikes) {}

std::optional<Pose> SvioOdometry::pnp_guess(const FrameFeatures& features) const {
  std::map<long, Eigen::Vector3d> points;
  for (const auto& [id, p] : window_.landmark_points()) points.emplace(id, p);
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> normalized;
  for (const TrackedFeature& f : features.features) {
    const auto it = points.find(f.id);
    if (it == points.end() || !f.left_normalized) continue;
    world.push_back(it->second);
    normalized.push_back(*f.left_normalized);
  }
  const auto pnp =
      solve_pnp_ransac(world, normalized, settings_.pnp_threshold_px / rig_.left_focal_px,
                       settings_.seed + static_cast<unsigned long long>(features.t));
  if (!pnp || pnp->inliers.size() < 12) return std::nullopt;
  // T_IR_imu = T_IR_left T_left_imu with T_IR_left = T_left_IR^-1.
  return pnp->T_cam_world.inverse() * rig_.T_left_imu;
}

SvioEstimate SvioOdometry::estimate_frame(const PendingFrame& frame, const ImuSample& at_frame) {
  const auto t0 = std::chrono::steady_clock::now();
  SvioEstimate out;
  out.t = frame.t_imu;
  out.frontend_s = frame.frontend_s;
  for (const auto& f : frame.features.features) out.features += f.left.has_value();
  out.stereo_matches = frame.features.stereo_matches;
  out.lost_in_tracking = frame.features.lost_in_tracking;
  out.lost_to_ransac = frame.features.lost_to_ransac;
  out.new_features = frame.features.new_features;
  out.parallax_px = frame.features.parallax_px;
  out.track_ratio = frame.features.track_ratio;
  FrameFeatures features = frame.features;
  features.t = frame.t_imu;
  if (!window_.started()) {
    // The first frame after the start: IR is the IMU's gravity-aligned pose
    // here (origin at the IMU).
    NavigationState start = start_->state;
    start.t = frame.t_imu;
    window_.start(start, features, start_->prior);
    frames_since_start_ = 0;
    pnp_keyframe_rotations_ = {start.T_IR_imu.q};
    pnp_keyframes_complete_ = true;
    out.state = start;
    out.keyframe = true;
    out.started = start_->description;
  } else {
    if (since_keyframe_->end() < at_frame.t) since_keyframe_->add(at_frame);
    ++frames_since_start_;
    const bool pnp_phase = frames_since_start_ <= settings_.pnp_frames;
    const std::optional<Pose> guess = pnp_phase ? pnp_guess(features) : std::nullopt;
    const WindowFrameEstimate e = imu_gap_s_ ? window_.restart_after_imu_gap(features, *imu_gap_s_)
                                             : window_.add_frame(features, *since_keyframe_, guess);
    imu_gap_s_.reset();
    out.state = e.state;
    out.covariance = e.covariance;
    out.keyframe = e.keyframe;
    out.reinitialized = e.reinitialized;
    out.rebuilt = e.rebuilt;
    out.landmarks_used = e.landmarks_used;
    out.health = e.verdict;
    out.signals = e.signals;
    if (e.reinitialized || e.rebuilt) {
      frames_since_start_ = 0;
      pnp_keyframe_rotations_ = {e.state.T_IR_imu.q};
    } else if (pnp_phase && e.keyframe) {
      pnp_keyframes_complete_ &= guess.has_value();
      if (guess) pnp_keyframe_rotations_.push_back(guess->q);
    }
    if (frames_since_start_ == settings_.pnp_frames && pnp_keyframes_complete_) {
      // Eq. 10 over the PnP keyframes of the window, before it runs on its own.
      std::vector<Eigen::Quaterniond> q_vision;
      for (std::size_t k = 1; k < pnp_keyframe_rotations_.size(); ++k)
        q_vision.push_back(pnp_keyframe_rotations_[k - 1].conjugate() * pnp_keyframe_rotations_[k]);
      gyro_refined_ |= window_.refine_gyro_bias(q_vision);
    }
  }
  tracker_.set_keyframe(frame.features.t, out.keyframe);
  if (out.keyframe || !since_keyframe_) {
    // A new keyframe: integrate from here at its biases.
    const NavigationState& k = window_.last_keyframe_state();
    since_keyframe_.emplace(noise_, k.accel_bias, k.gyro_bias);
    for (const auto& [from, to] : unmeasured_)
      if (to > at_frame.t) since_keyframe_->add_gap(from, to, gap_noise());
    since_keyframe_->add(at_frame);
  }
  out.relative_covariance = out.covariance + previous_covariance_.value_or(out.covariance);
  previous_covariance_ = out.covariance;
  imu_rate_state_ = out.state;
  imu_rate_state_->t = at_frame.t;
  out.T_world_IR = world_anchor();
  out.backend_s = seconds_since(t0);
  return out;
}

void SvioOdometry::set_world_anchor(const Pose& T_world_IR) {
  const std::array<double, 4> anchor = anchor_from_pose(T_world_IR);
  window_.set_window_state(StateKind::kWorldAnchor, {anchor.begin(), anchor.end()});
}

std::optional<Pose> SvioOdometry::world_anchor() const {
  const std::vector<double>* a = window_.window_state(StateKind::kWorldAnchor.name);
  if (a == nullptr) return std::nullopt;
  return anchor_pose({(*a)[0], (*a)[1], (*a)[2], (*a)[3]});
}

void SvioOdometry::complete(const PendingFrame& frame, const ImuSample& at_frame,
                            std::vector<SvioEstimate>* out) {
  if (!start_) {
    // Auto: the dynamic start once the stationary check has seen motion
    // (keyframes are collected before, so that it can start at once).
    const bool may_start =
        settings_.start_mode == SvioSettings::StartMode::kDynamic || motion_seen_;
    std::optional<DynamicInit> init =
        dynamic_initializer_.add_frame(frame.t_imu, frame.features, may_start);
    if (!init) {
      ++dropped_;
      return;
    }
    dynamic_ = *init;
    Start s;
    s.t = init->t;
    s.state.T_IR_imu = Pose(Eigen::Vector3d::Zero(), init->q_IR_imu);
    s.state.v_IR = init->v_IR;
    s.state.gyro_bias = init->gyro_bias;
    // The start prior widened to what the alignment knows (2 sigma of its
    // least-squares spread; the gyro bias unobserved without rotation).
    StartPriorSettings prior = settings_.window.start_prior;
    prior.velocity_mps = std::max(prior.velocity_mps, 2.0 * init->velocity_sigma_mps);
    prior.tilt_rad = std::max(prior.tilt_rad, 2.0 * init->gravity_direction_sigma_rad);
    if (!init->gyro_bias_observable) prior.gyro_bias = std::max(prior.gyro_bias, 0.05);
    s.prior = prior;
    s.description = describe(*init);
    start_ = std::move(s);
  } else if (frame.t_imu <= start_->t && !window_.started()) {
    ++dropped_;  // before the stationary start's last sample
    return;
  }
  out->push_back(estimate_frame(frame, at_frame));
}

namespace {

// One midpoint step of the navigation state between two IMU samples at the
// state's biases (the mean of the preintegration, Eq. 6-8).
NavigationState propagate(NavigationState s, const ImuSample& a, const ImuSample& b,
                          double gravity) {
  const double dt = ns_to_seconds(b.t - a.t);
  const Eigen::Vector3d g(0.0, 0.0, -gravity);
  const Eigen::Quaterniond q0 = s.T_IR_imu.q;
  const Eigen::Quaterniond q1 =
      (q0 * exp_so3(0.5 * (a.gyro + b.gyro) * dt - s.gyro_bias * dt)).normalized();
  const Eigen::Vector3d acc =
      0.5 * (q0 * (a.accel - s.accel_bias) + q1 * (b.accel - s.accel_bias)) + g;
  s.T_IR_imu.p += s.v_IR * dt + 0.5 * acc * dt * dt;
  s.v_IR += acc * dt;
  s.T_IR_imu.q = q1;
  s.t = b.t;
  return s;
}

}  // namespace

std::vector<SvioEstimate> SvioOdometry::process(const SensorEvent& event) {
  std::vector<SvioEstimate> out;
  switch (event.kind) {
    case SensorEvent::Kind::kMeasurement:
      if (takes_source(event.measurement.source))
        window_.add_measurement(event.measurement.source, event.measurement.t,
                                event.measurement.values);
      break;
    case SensorEvent::Kind::kStereo:
      process_frame(event.stereo, &out);
      break;
    case SensorEvent::Kind::kImu:
      process_imu(event.imu, &out);
      break;
  }
  return out;
}

// A stereo frame: counted against the stream's period, tracked, and held
// until the IMU reaches its time.
void SvioOdometry::process_frame(const StereoFrame& stereo, std::vector<SvioEstimate>* estimates) {
  std::vector<SvioEstimate>& out = *estimates;
  const TimeNs t = stereo.t;
  if (!takes_frame(t)) {
    ++(t == *last_frame_t_ ? frame_counts_.repeated : frame_counts_.out_of_order);
    return;
  }
  if (last_frame_t_) {
    const TimeNs interval = t - *last_frame_t_;
    if (frame_period_ns_ == 0) {
      constexpr std::size_t kPeriodSamples = 31;
      first_intervals_.push_back(interval);
      if (first_intervals_.size() == kPeriodSamples) {
        std::nth_element(first_intervals_.begin(), first_intervals_.begin() + kPeriodSamples / 2,
                         first_intervals_.end());
        frame_period_ns_ = first_intervals_[kPeriodSamples / 2];
      }
    } else if (2 * interval > 3 * frame_period_ns_) {
      ++frame_counts_.gaps;
      frame_counts_.missing += std::max<long>(
          1,
          std::lround(static_cast<double>(interval) / static_cast<double>(frame_period_ns_)) - 1);
    }
  }
  last_frame_t_ = t;
  const auto t0 = std::chrono::steady_clock::now();
  PendingFrame frame;
  frame.t_imu = stereo.t + timeshift_ns_;
  // The gyro's rotation since the last keyframe, in the left camera, takes
  // rotation out of the keyframe parallax.
  std::optional<Eigen::Matrix3d> R_now_keyframe;
  if (since_keyframe_ && start_) {
    const Eigen::Matrix3d R_cam_imu = rig_.T_left_imu.q.toRotationMatrix();
    R_now_keyframe = R_cam_imu * since_keyframe_->delta_q().toRotationMatrix().transpose() *
                     R_cam_imu.transpose();
  }
  frame.features = tracker_.track(stereo.t, stereo.left, stereo.right,
                                  R_now_keyframe ? &*R_now_keyframe : nullptr);
  frame.frontend_s = seconds_since(t0);
  const bool dynamic_allowed = settings_.start_mode != SvioSettings::StartMode::kStationary;
  if (!start_) {
    // Frames before the start keep the tracker going and show the
    // stationary check whether the view stands still; the dynamic start
    // takes them once the IMU has reached them.
    std::map<long, Eigen::Vector2d> left_tracks;
    for (const TrackedFeature& f : frame.features.features)
      if (f.left) left_tracks.emplace(f.id, *f.left);
    initializer_.add_frame(frame.t_imu, left_tracks);
    if (!dynamic_allowed) {
      ++dropped_;
      return;
    }
  } else if (frame.t_imu <= start_->t && !window_.started()) {
    ++dropped_;
    return;
  }
  pending_.push_back(std::move(frame));
  // A frame at (or, with a time shift, before) the last IMU sample is
  // complete now; the IMU's own stamp stands in for it.
  while (!pending_.empty() && last_imu_ && pending_.front().t_imu <= last_imu_->t) {
    complete(pending_.front(), *last_imu_, &out);
    pending_.pop_front();
  }
}

// An IMU sample: checked, filtered, the start's stationary check, gaps
// bridged or restarting the window, and the frames it completes.
void SvioOdometry::process_imu(const ImuSample& imu, std::vector<SvioEstimate>* estimates) {
  std::vector<SvioEstimate>& out = *estimates;
  if (!imu.gyro.allFinite() || !imu.accel.allFinite())
    throw InputError("IMU sample at " + std::to_string(imu.t) + " ns is not finite");
  if (last_imu_ && imu.t <= last_imu_->t)
    throw InputError("IMU sample at " + std::to_string(imu.t) +
                     " ns does not follow the previous one (" + std::to_string(last_imu_->t) +
                     " ns)");
  const bool clipped = saturation_.add(imu);
  const ImuSample sample = spike_filter_.filter(imu);
  // A clipped reading is no measurement of the motion: the step to it is
  // integrated as a bridged gap's (its value kept, its noise the gap's).
  if (clipped && last_imu_ && window_.started()) unmeasured(last_imu_->t, sample.t);
  if (!start_) {
    if (settings_.start_mode != SvioSettings::StartMode::kDynamic) {
      if (auto init = initializer_.add(sample)) {
        stationary_ = *init;
        Start s;
        s.t = init->t;
        s.state.T_IR_imu = Pose(Eigen::Vector3d::Zero(), init->q_IR_imu);
        s.state.gyro_bias = init->gyro_bias;
        s.description = describe(*init);
        start_ = std::move(s);
      }
      motion_seen_ |= initializer_.moving();
    }
    dynamic_initializer_.add_imu(sample);
  }
  const SvioHealthSettings& health = settings_.window.health;
  const double gap_s = last_imu_ ? ns_to_seconds(sample.t - last_imu_->t) : 0.0;
  if (last_imu_ && window_.started() && gap_s > health.max_imu_gap_s &&
      gap_s <= health.max_bridged_imu_gap_s) {
    // Bridged: the preintegrations spanning the gap take it with the noise of
    // unmeasured motion; the frames inside complete as the IMU reaches them.
    ++imu_gaps_;
    ++imu_gaps_bridged_;
    unmeasured(last_imu_->t, sample.t);
  } else if (last_imu_ && window_.started() && gap_s > health.max_imu_gap_s) {
    // Nothing measured the motion since the last sample: the frames inside
    // the gap are dropped, integration starts again here and the next frame
    // restarts the window (SlidingWindowEstimator::restart_after_imu_gap).
    imu_gap_s_ = ns_to_seconds(sample.t - last_imu_->t);
    ++imu_gaps_;
    while (!pending_.empty() && pending_.front().t_imu < sample.t) {
      pending_.pop_front();
      ++imu_gap_frames_;
    }
    const NavigationState& k = window_.last_keyframe_state();
    since_keyframe_.emplace(noise_, k.accel_bias, k.gyro_bias);
    imu_rate_state_.reset();
    last_imu_.reset();
  }
  // Frames whose time the IMU has now reached.
  while (!pending_.empty() && pending_.front().t_imu <= sample.t) {
    const ImuSample at_frame =
        last_imu_ ? interpolate(*last_imu_, sample, pending_.front().t_imu) : sample;
    complete(pending_.front(), at_frame, &out);
    pending_.pop_front();
  }
  if (since_keyframe_ && since_keyframe_->end() < sample.t) since_keyframe_->add(sample);
  if (imu_rate_state_ && last_imu_ && imu_rate_state_->t < sample.t) {
    const ImuSample from = imu_rate_state_->t > last_imu_->t
                               ? interpolate(*last_imu_, sample, imu_rate_state_->t)
                               : *last_imu_;
    imu_rate_state_ = propagate(*imu_rate_state_, from, sample, noise_.gravity);
  }
  last_imu_ = sample;
}

void SvioOdometry::resume_at(const NavigationState& state) {
  if (start_ || last_imu_ || last_frame_t_)
    throw Error("SvioOdometry::resume_at: SVIO has already taken events");
  Start s;
  s.t = state.t - 1;  // the frame at state.t is the window's first
  s.state = state;
  s.description = "resumed at " + format_seconds(state.t) + " s from the run's logged state";
  start_ = std::move(s);
}

void SvioOdometry::unmeasured(TimeNs from, TimeNs to) {
  if (since_keyframe_) since_keyframe_->add_gap(from, to, gap_noise());
  unmeasured_.emplace_back(from, to);
  // Preintegrations begin at keyframes: what ended before the last one is done.
  const TimeNs oldest_needed = since_keyframe_ ? since_keyframe_->start() : from;
  while (!unmeasured_.empty() && unmeasured_.front().second <= oldest_needed)
    unmeasured_.pop_front();
}

ImuNoiseParameters SvioOdometry::gap_noise() const {
  ImuNoiseParameters n = noise_;
  n.accel_noise_density = settings_.window.health.gap_accel_density;
  n.gyro_noise_density = settings_.window.health.gap_gyro_density;
  return n;
}

std::string SvioOdometry::unestimated_frames_summary() const {
  const long after_imu = frames_waiting_for_imu();
  if (imu_gap_frames_ == 0 && after_imu == 0) return {};
  char text[200];
  std::snprintf(text, sizeof text,
                "%ld frames not estimated: %ld in %ld IMU gaps (svio.health.max_imu_gap_s), %ld "
                "after the IMU's last sample",
                imu_gap_frames_ + after_imu, imu_gap_frames_, imu_gaps_, after_imu);
  return text;
}

}  // namespace fmc
