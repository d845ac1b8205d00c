// SVIO end to end (paper Sec. 3.2): the KLT frontend, the stationary
// initialisation, PnP for the first frames with the Eq. 10 gyro-bias
// refinement, and the sliding-window backend, driven by sensor events in
// timestamp order. A frame is estimated as soon as the IMU has reached its
// time (one IMU sample of latency); nothing looks further ahead.
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.hpp"
#include "core/camera_model.hpp"
#include "frontends/imu_spike_filter.hpp"
#include "frontends/sensor_stream.hpp"
#include "frontends/stationary_initializer.hpp"
#include "frontends/stereo_klt_tracker.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/svio/visual_inertial_initializer.hpp"

namespace fmc {

struct SvioSettings {
  // How SVIO starts (`svio.initialization.mode`): stationary (the paper's,
  // Sec. 3.2.2), dynamic (visual-inertial, in flight) or auto (stationary
  // first; dynamic once the stationary check has seen the drone move).
  enum class StartMode { kStationary, kDynamic, kAuto } start_mode = StartMode::kAuto;
  StationaryInitSettings initialization;
  DynamicInitSettings dynamic_initialization;
  KltTrackerSettings frontend;
  SlidingWindowSettings window;
  // The estimator's IMU noise model: the calibration's (Kalibr) densities and
  // random walks times these factors (1: as calibrated; an ablation knob;
  // what 0.1x gyro walk did: docs/decisions/svio_window.md).
  struct ImuNoiseScale {
    double gyro_noise = 1.0, accel_noise = 1.0, gyro_random_walk = 1.0, accel_random_walk = 1.0;
  } imu_noise_scale;
  ImuSpikeSettings
      imu_spikes;       // single-sample IMU spikes held out (frontends/imu_spike_filter.hpp)
  int pnp_frames = 15;  // frames after the start posed by PnP first
  double pnp_threshold_px = 2.0;  // RANSAC inlier threshold
  unsigned long long seed = 1;
};

// Reads the `svio` section (frontend, window, initialization, pnp_frames,
// pnp_threshold_px); `seed` is the pipeline's.
SvioSettings read_svio_settings(const ConfigNode& svio, const Registries& registries,
                                unsigned long long seed);

struct SvioEstimate {
  TimeNs t = 0;  // IMU time of the frame (camera stamp + timeshift_cam_imu)
  NavigationState state;
  // Pose covariance given the window ([delta p, delta theta], world frame).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  // Of the motion since the previous output: the two poses' covariances
  // summed (errors taken as independent, which overstates it: both are
  // relative to the same window). What adaptive fusion weights use.
  Eigen::Matrix<double, 6, 6> relative_covariance = Eigen::Matrix<double, 6, 6>::Identity();
  bool keyframe = false;
  bool reinitialized = false;  // the window restarted (diverged): the fusion cuts the chain
  bool rebuilt = false;        // the window was rebuilt at this frame (degraded)
  std::string started;         // at the window's first frame: how SVIO started (one line)
  int features = 0;            // tracked in the left image
  int landmarks_used = 0;      // in the frame's own solve
  // The frontend's account of the frame (FrameFeatures).
  int stereo_matches = 0, lost_in_tracking = 0, lost_to_ransac = 0, new_features = 0;
  double parallax_px = 0.0, track_ratio = 1.0;
  double frontend_s = 0.0, backend_s = 0.0;
  // Where IR sits in the world, when the window holds tags (its world_anchor
  // state, tightly coupled): the frame's world pose is T_world_IR T_IR_imu.
  std::optional<Pose> T_world_IR;
  // The window's health at this frame and the signals it was judged from
  // (graph/svio/svio_health.hpp); a `diverged` frame is where the window restarted.
  SvioHealthVerdict health;
  WindowSignals signals;
};

class SvioOdometry {
 public:
  SvioOdometry(SvioSettings settings, const CameraChain& cameras, const ImuCalibration& imu,
               const Registries& registries);

  // Consumes one event; returns the frames it completed (usually zero or one).
  // Throws fmc::Error on a non-finite or non-monotonic IMU sample.
  std::vector<SvioEstimate> process(const SensorEvent& event);

  // Continues a run from its logged state at the frame at state.t (IMU
  // time; a resumed run): frames before it are tracked and dropped, and the
  // window starts there at `state` with the start prior, the IR frame kept.
  // Before any event.
  void resume_at(const NavigationState& state);
  bool initialized() const { return start_.has_value(); }
  // The stationary start's findings, when SVIO started that way.
  const std::optional<StationaryInit>& initialization() const { return stationary_; }
  // The dynamic start's, when it started that way.
  const std::optional<DynamicInit>& dynamic_initialization() const { return dynamic_; }
  const SlidingWindowEstimator& window() const { return window_; }
  // Whether a window factor takes measurements of `source` (an
  // svio.window.factors entry with `source:`); process() hands them on.
  bool takes_source(const std::string& source) const {
    for (const auto& m : window_.settings().measurement_factors)
      if (m.source == source) return true;
    return false;
  }
  // Starts the window's world anchor of IR at T_world_IR (its yaw and
  // position: both frames are gravity-aligned), for tags inside the window.
  void set_world_anchor(const Pose& T_world_IR);
  // The window's world anchor of IR, once it holds one.
  std::optional<Pose> world_anchor() const;
  long frames_dropped_before_init() const { return dropped_; }
  // IMU gaps (svio.health.max_imu_gap_s) and the frames inside them, dropped.
  long imu_gaps() const { return imu_gaps_; }
  // Of those, the gaps bridged (svio.health.max_bridged_imu_gap_s).
  long imu_gaps_bridged() const { return imu_gaps_bridged_; }
  // IMU readings replaced as single-sample spikes (svio.imu_spikes).
  long imu_spikes() const { return spike_filter_.spikes(); }
  // IMU samples with an axis clipped at the sensor's range (counted only).
  long imu_clipped() const { return saturation_.clipped(); }
  long frames_dropped_in_imu_gaps() const { return imu_gap_frames_; }
  // Frames the IMU has not reached (at the end of a stream: after its last sample).
  long frames_waiting_for_imu() const { return static_cast<long>(pending_.size()); }
  // The camera stream's account: frames whose stamp is not after the previous
  // frame's (skipped: repeated at the same stamp, or out of order), and gaps
  // in it (an interval over 1.5 camera periods; the period is the median of
  // the first 31 intervals) with the frames they are estimated to miss.
  bool takes_frame(TimeNs t) const { return !last_frame_t_ || t > *last_frame_t_; }
  struct FrameStreamCounts {
    long repeated = 0, out_of_order = 0, gaps = 0, missing = 0;
  };
  const FrameStreamCounts& frame_stream_counts() const { return frame_counts_; }
  // "N frames not estimated: ..." naming both causes, or empty when every
  // frame the IMU covered was estimated.
  std::string unestimated_frames_summary() const;
  bool gyro_bias_refined() const { return gyro_refined_; }
  // The state at the last IMU sample, propagated from the last frame's
  // estimate (IMU-rate output); empty before the first estimate.
  const std::optional<NavigationState>& imu_rate_state() const { return imu_rate_state_; }

 private:
  void process_frame(const StereoFrame& stereo, std::vector<SvioEstimate>* estimates);
  void process_imu(const ImuSample& imu, std::vector<SvioEstimate>* estimates);
  struct PendingFrame {
    TimeNs t_imu = 0;
    FrameFeatures features;
    double frontend_s = 0.0;
  };
  // The state the window starts from and when: frames after t (stationary)
  // or from t on (dynamic) are estimated.
  struct Start {
    TimeNs t = 0;
    NavigationState state;
    std::optional<StartPriorSettings> prior;  // the window's default when empty
    std::string description;
  };
  // A frame the IMU has reached: estimated, offered to the dynamic start, or dropped.
  void complete(const PendingFrame& frame, const ImuSample& at_frame,
                std::vector<SvioEstimate>* out);
  SvioEstimate estimate_frame(const PendingFrame& frame, const ImuSample& at_frame);
  std::optional<Pose> pnp_guess(const FrameFeatures& features) const;
  // The noise of a bridged IMU gap (svio.health.gap_*_density).
  ImuNoiseParameters gap_noise() const;
  // [from, to] integrated as unmeasured motion from now on.
  void unmeasured(TimeNs from, TimeNs to);

  SvioSettings settings_;
  CameraModel left_model_, right_model_;
  StereoRig rig_;
  ImuNoiseParameters noise_;
  TimeNs timeshift_ns_ = 0;
  StereoKltTracker tracker_;
  StationaryInitializer initializer_;
  VisualInertialInitializer dynamic_initializer_;
  SlidingWindowEstimator window_;
  std::optional<StationaryInit> stationary_;
  std::optional<DynamicInit> dynamic_;
  std::optional<Start> start_;
  bool motion_seen_ = false;  // the stationary check saw the drone move (auto)
  ImuSpikeFilter spike_filter_;
  ImuSaturationCounter saturation_;
  std::optional<ImuSample> last_imu_;
  // The IMU gap (s) the next estimated frame restarts the window after.
  std::optional<double> imu_gap_s_;
  std::optional<ImuPreintegrator> since_keyframe_;
  std::deque<PendingFrame> pending_;
  long frames_since_start_ = 0;
  long dropped_ = 0;
  long imu_gaps_ = 0, imu_gap_frames_ = 0, imu_gaps_bridged_ = 0;
  // Stretches of the IMU stream nothing measured ([from, to]: a bridged gap,
  // a clipped sample), integrated with gap_noise(); kept while a
  // preintegration begun inside one may still need it.
  std::deque<std::pair<TimeNs, TimeNs>> unmeasured_;
  std::optional<TimeNs> last_frame_t_;
  std::vector<TimeNs> first_intervals_;  // until the camera period is known
  TimeNs frame_period_ns_ = 0;
  FrameStreamCounts frame_counts_;
  bool gyro_refined_ = false;
  std::vector<Eigen::Quaterniond> pnp_keyframe_rotations_;  // PnP phase, oldest first
  bool pnp_keyframes_complete_ = true;
  std::optional<NavigationState> imu_rate_state_;
  std::optional<Eigen::Matrix<double, 6, 6>> previous_covariance_;
};

}  // namespace fmc
