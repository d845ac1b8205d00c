// The SVIO backend (paper Sec. 3.2.3, Eq. 11-17): a sliding window of
// keyframes with states x_k = (p, q, v, b_a, b_g) in the gravity-aligned
// frame IR, landmarks as inverse depths along their anchor keyframe's left
// bearing, and the factors
//   imu_preintegration    between consecutive keyframes (Eq. 15);
//   stereo_reprojection   left and right observations in other keyframes
//                         (Eq. 16-17), and stereo_depth for the anchor's own
//                         right observation, all under a robust loss;
//   marginalization_prior the Schur complement of the marginalised oldest
//                         keyframe and the landmarks anchored in it (Eq. 14).
// Factor types come from the registry by their YAML names, so a plugin with
// the same states can replace any of them, and each can be switched off or
// re-weighted. Frames that are not keyframes are tracked against the fixed
// window (motion-only: their pose and speed-bias, with the IMU factor from the
// last keyframe and their observations); their preintegration is merged by
// integrating from the last keyframe, so no IMU information is lost.
#pragma once

#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <array>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/pose.hpp"
#include "factors/imu_preintegration.hpp"
#include "factors/registries.hpp"
#include "frontends/frame_features.hpp"
#include "frontends/triangulation.hpp"
#include "graph/svio/svio_health.hpp"

namespace fmc {

struct Marginalization;

// One factor family of the window as named in YAML.
struct WindowFactorSettings {
  bool enabled = false;
  std::string type;  // registered factor type
  std::string loss_yaml = "{type: trivial}";
  double weight = 1.0;  // scales the robustified cost
};

// A factor group on one keyframe's states (pose, speed_bias, or both) fed by
// a measurement source: an `svio.window.factors` entry with `source:`, e.g.
// a plugin's altitude from a barometer. Each keyframe takes the source's
// measurement nearest its stamp within max_time_difference_s; the factor
// stays with the keyframe into the marginalisation prior.
struct WindowMeasurementFactorSettings {
  std::string group, type, source;
  std::string loss_yaml = "{type: trivial}";
  double weight = 1.0;        // scales the robustified cost
  std::vector<double> sigma;  // per residual entry
  double max_time_difference_s = 0.05;
};

// Standard deviations of the start state's prior (with marginalization_prior
// on): position and yaw pin the gauge, tilt and biases what the stationary
// initialisation knows.
struct StartPriorSettings {
  double position_m = 1e-3, yaw_rad = 1e-3, tilt_rad = 0.01;
  double velocity_mps = 0.05, accel_bias = 0.05, gyro_bias = 0.003;
};

// Tags inside the window: the corners a keyframe takes of a factor on IR's
// world anchor are judged together against the keyframe's pose and the anchor
// before they enter the solve. Beyond the chi-square bound (`quantile` for
// 2 x corners dof) the anchor alone is fitted to them: if that moves the
// keyframe's world position by at most what SVIO may have drifted since the
// last corners taken (min_drift_m + drift_fraction x the path since), the
// window re-anchors (forgets what its prior held of the anchor and starts it
// at the fit); farther (a mis-identified or flipped bundle), the corners are
// dropped.
struct TagGateSettings {
  bool enabled = true;
  double quantile = 0.999;
  double drift_fraction = 0.02;
  double min_drift_m = 0.3;
};

TagGateSettings read_tag_gate_settings(const ConfigNode& node);

struct SlidingWindowSettings {
  int keyframes = 10;
  double pixel_sigma = 1.0;       // reprojection noise, pixels
  double outlier_px = 3.0;        // observations further off are dropped after a solve
  int max_landmark_outliers = 2;  // a landmark with this many is dropped, its track ignored
  double max_keyframe_interval_s = 0.5;
  int max_iterations = 8;           // per window solve
  double max_solver_time_s = 0.05;  // per window solve
  int tracking_iterations = 4;      // per motion-only solve
  StereoTriangulationLimits triangulation;
  double min_triangulation_angle_rad = 0.02;  // two-view initialisation of a landmark
  // Whether a landmark without a stereo depth at its anchor may start from two
  // views (the anchor's left camera and a later keyframe). In a turn in place
  // the angle between them is rotation error and track noise, not baseline.
  // The measurements behind these defaults: docs/decisions/svio_window.md.
  bool two_view_landmarks = true;
  // The least distance between the two camera centres of a two-view start (0:
  // any): without baseline the depth is not observed, whatever the angle.
  double two_view_min_baseline_m = 0.0;
  // A new landmark whose other views in the window disagree with its depth
  // (as many beyond outlier_px as max_landmark_outliers) stays uninitialised.
  bool validate_new_landmarks = true;
  // With svio.frontend.edge_noise_ratio: whether the outlier gates measure
  // the error in the observations' noise shapes (an edge track may slide
  // along its edge) or in plain pixels (a slide beyond outlier_px is dropped).
  bool edge_noise_in_outlier_gate = false;
  // A landmark whose right-camera ray is parallel to its left one within this
  // many pixels is beyond the stereo baseline's reach: it starts at the far
  // limit (triangulation.max_depth_m) and is kept for the rotation it
  // constrains (0: far points are dropped; configs/pipelines/defaults.yaml
  // sets 1.2 with two_view_landmarks off).
  double far_point_disparity_px = 0.0;
  // Divergence: beyond these the window restarts from the last good state.
  double max_speed_mps = 20.0, max_accel_bias = 1.0, max_gyro_bias = 0.3;
  StartPriorSettings start_prior;
  TagGateSettings tag_gate;
  WindowFactorSettings imu{true, "imu_preintegration", "{type: trivial}", 1.0};
  WindowFactorSettings left{true, "stereo_reprojection", "{type: huber, scale: 1.0}", 1.0};
  WindowFactorSettings right{true, "stereo_reprojection", "{type: huber, scale: 1.0}", 1.0};
  WindowFactorSettings depth{true, "stereo_depth", "{type: huber, scale: 1.0}", 1.0};
  WindowFactorSettings prior{true, "marginalization_prior", "", 1.0};
  std::vector<WindowMeasurementFactorSettings> measurement_factors;
  // The health monitor (`svio.health`): a `diverged` verdict restarts the
  // window like the plausibility bounds above.
  SvioHealthSettings health;
};

// What a factor type can be in the window, from its state kinds (the rule
// read_sliding_window_settings applies).
enum class WindowFactorRole {
  kNone,
  kImu,
  kReprojection,
  kStereoDepth,
  kKeyframeMeasurement,
  kPrior  // variable arity: the marginalisation prior
};
WindowFactorRole window_factor_role(const FactorType& type);
// A keyframe factor may also tie shared states (is_shared_state_kind): one of
// each such kind lives in the window, starts at zero and is kept across
// slides and restarts; the marginalisation prior keeps what the marginalised
// keyframes knew of it.

// Reads the `svio.window` section; factor types are checked in `registries`.
SlidingWindowSettings read_sliding_window_settings(const ConfigNode& node,
                                                   const Registries& registries);

// The calibrated stereo rig: T_cam_imu of each camera and its focal length.
struct StereoRig {
  Pose T_left_imu, T_right_imu;
  double left_focal_px = 1.0, right_focal_px = 1.0;
};

struct NavigationState {
  TimeNs t = 0;
  Pose T_IR_imu;
  Eigen::Vector3d v_IR = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
};

struct WindowFrameEstimate {
  NavigationState state;
  // Covariance of the pose (tangent [delta p, delta theta], world-frame
  // rotation perturbation) given the window, from the motion-only problem.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  bool keyframe = false;
  bool reinitialized = false;  // the window restarted at this frame (diverged)
  bool rebuilt = false;        // ... was rebuilt (degraded: its landmarks no longer fit)
  int landmarks_used = 0;      // observations of this frame in its solve
  double solve_time_s = 0.0;
  WindowSignals signals;      // what the health verdict was judged from
  SvioHealthVerdict verdict;  // of this frame (before a restart it caused)
};

struct SlidingWindowStatistics {
  long keyframes = 0, window_solves = 0, marginalizations = 0, reinitializations = 0;
  long landmarks_created = 0, outliers_removed = 0, landmarks_rejected = 0;
  // Observations left out of a solve because their point is behind the camera
  // at the current estimate (one such term would fail the whole solve).
  long observations_unevaluable = 0;
  long far_landmarks = 0;            // started at the far limit (beyond the stereo baseline)
  long initializations_refused = 0;  // new depths the landmark's other views contradicted
  double window_solve_s = 0.0, marginalization_s = 0.0, tracking_s = 0.0;  // summed
  long solver_iterations = 0;
  long health_restarts = 0;  // restarts the health monitor asked for (in reinitializations)
  long rebuilds = 0;         // window rebuilds (in reinitializations)
  // Source measurements (measurement_factors) tied to a keyframe, and those
  // no keyframe came near (or of a source no factor takes).
  long measurements_attached = 0, measurements_unused = 0;
  // Tags inside the window (TagGateSettings): keyframes whose corners were
  // taken, re-anchored on, or dropped.
  long tag_keyframes_taken = 0, tag_reanchors = 0, tag_keyframes_dropped = 0;
};

// One initialised landmark of the window, for diagnostics (`fmc-svil svio
// --landmark-log`): where it is, how it is seen and how well it fits.
struct WindowLandmark {
  long id = 0;
  TimeNs anchor_t = 0;                                // the frame it is anchored in
  Eigen::Vector2d bearing = Eigen::Vector2d::Zero();  // normalized, left camera at the anchor
  double depth_m = 0.0;                               // along the anchor's optical axis
  Eigen::Vector3d p_IR = Eigen::Vector3d::Zero();
  int other_frames = 0;  // window frames observing it besides the anchor
  int right_views = 0;
  double rms_px = 0.0;  // reprojection RMS (plain pixels) over its window views
};

class SlidingWindowEstimator {
 public:
  SlidingWindowEstimator(SlidingWindowSettings settings, const Registries& registries,
                         StereoRig rig, ImuNoiseParameters noise);
  ~SlidingWindowEstimator();
  SlidingWindowEstimator(const SlidingWindowEstimator&) = delete;
  SlidingWindowEstimator& operator=(const SlidingWindowEstimator&) = delete;

  // Starts the window at `state` with the first frame's features (stereo
  // triangulated at true scale). The first keyframe's pose is held fixed until
  // the first marginalisation, which fixes the gauge.
  // `prior`, when given, replaces the settings' start prior.
  void start(const NavigationState& state, const FrameFeatures& features,
             const std::optional<StartPriorSettings>& prior = std::nullopt);
  bool started() const { return !frames_.empty(); }

  // The next frame: `since_keyframe` preintegrates the IMU from the last
  // keyframe to this frame (at the last keyframe's biases); `guess`, when
  // given, replaces the IMU prediction as the initial pose (PnP).
  WindowFrameEstimate add_frame(const FrameFeatures& features,
                                const ImuPreintegrator& since_keyframe,
                                const std::optional<Pose>& guess = std::nullopt);

  // The first frame after an IMU gap of `gap_s` (svio.health.max_imu_gap_s):
  // no preintegration spans the gap, so the window restarts here (diverged)
  // at the pose the window's landmarks give this frame alone (the last
  // keyframe's when vision cannot place it), the last ok keyframe's gravity
  // direction and biases, and the velocity of before the gap under the
  // restart's wide prior.
  WindowFrameEstimate restart_after_imu_gap(const FrameFeatures& features, double gap_s);

  // A measurement of `source` at `t` (the values a measurement factor of that
  // source takes): held until a keyframe near `t` takes it. Throws fmc::Error
  // when its size does not fit the factor or a value is not finite.
  void add_measurement(const std::string& source, TimeNs t, const std::vector<double>& values);

  // Eq. 10 on the window: the keyframes' relative rotations `q_vision` (one
  // per consecutive pair, oldest first) refine the gyroscope bias; applied
  // when observable. Returns whether it was applied.
  bool refine_gyro_bias(const std::vector<Eigen::Quaterniond>& q_vision);

  const NavigationState& last_keyframe_state() const;
  // The landmarks in IR (initialised ones), for PnP and plots.
  std::vector<std::pair<long, Eigen::Vector3d>> landmark_points() const;
  std::vector<WindowLandmark> window_landmarks() const;
  std::size_t window_size() const { return frames_.size(); }
  const SlidingWindowStatistics& statistics() const { return statistics_; }
  // The window's shared state of the kind named `kind` (is_shared_state_kind),
  // null while no factor has tied one.
  const std::vector<double>* window_state(const std::string& kind) const;
  // Sets the window's shared state of `kind` (is_shared_state_kind) to
  // `values` (its parameter size), creating it: a start better than zero
  // (the world anchor from the first tag fix). Throws fmc::Error otherwise.
  void set_window_state(const StateKind& kind, const std::vector<double>& values);
  const SlidingWindowSettings& settings() const { return settings_; }

 private:
  struct Frame;
  struct Landmark;
  struct Problem;

  struct Term {
    std::unique_ptr<ceres::CostFunction> cost;
    const ceres::LossFunction* loss = nullptr;
    std::vector<double*> blocks;
  };

  NavigationState predict(const ImuPreintegrator& since_keyframe) const;
  // Eq. 15 solved for the state at the preintegration's end, from `from` at
  // its biases (first-order bias correction).
  NavigationState propagate(const NavigationState& from, const ImuPreintegrator& pre) const;
  // The state a restart at `t` begins from (see add_frame).
  NavigationState restart_state(const NavigationState& predicted,
                                const ImuPreintegrator& since_keyframe, TimeNs t) const;
  std::optional<Term> imu_term(Frame* i, Frame* j) const;
  // The measurement factors tied to `frame` (add_measurement), and one of them.
  std::vector<Term> measurement_terms(Frame* frame);
  Term measurement_term(Frame* frame, std::size_t index);
  // Ties to `frame` each source's pending measurement nearest its stamp.
  void attach_measurements(Frame* frame);
  // Whether a measurement factor ties a pose (then no gauge is held).
  bool poses_measured() const;
  // Judges the corners `frame` has just taken of `factor` (on IR's world
  // anchor), from `first` on in frame->measurements: kept, kept after
  // re-anchoring, or dropped (TagGateSettings; sliding_window_tags.cpp).
  void gate_tag_corners(Frame* frame, std::size_t factor, std::size_t first);
  // Integrates the world anchor out of the prior: the window forgets what
  // its past held of where IR sits in the world.
  void forget_anchor_in_prior();
  std::unique_ptr<ceres::CostFunction> visual_cost(const WindowFactorSettings& family,
                                                   const Eigen::Vector2d& bearing,
                                                   const Eigen::Vector2d& observed,
                                                   const Eigen::Matrix2d& noise_shape, bool right,
                                                   TimeNs stamp) const;
  // The visual factors of a landmark over the window's observations.
  std::vector<Term> visual_terms(Landmark* landmark);
  // Motion-only solve of `current` against the fixed window (and the IMU
  // factor from the last keyframe unless with_imu is false: vision alone).
  WindowFrameEstimate track(Frame* current, const FrameFeatures& features, bool with_imu = true);
  // Whether every tracked feature (kFrozenMinFeatures at least) sits where it
  // was in the previous frame to the bit: a repeated image.
  bool camera_frozen(const FrameFeatures& features) const;
  void remember_frame(const FrameFeatures& features);
  static constexpr int kFrozenMinFeatures = 8;
  // A restart's prior on velocity (m/s): it is not known better after a divergence.
  static constexpr double kRestartVelocitySigma = 1.0;
  void add_observations(Frame* frame, const FrameFeatures& features);
  void initialize_landmarks(const Frame& newest);
  void solve_window();
  void hold_gauge(const Pose& oldest_before);
  void remove_outliers();
  void marginalize_oldest();
  // Makes the prior of settings_.prior's type from a linearisation (none
  // when it keeps no direction), stamped with the marginalised state's time.
  void set_prior(Marginalization marginalization, TimeNs stamp);
  bool diverged(const NavigationState& state) const;
  // `implausible`: the state left its bounds (biases and tilt unknown too).
  void restart(const NavigationState& state, const FrameFeatures& features, bool implausible);
  Eigen::Vector3d landmark_in_world(const Landmark& landmark) const;
  // Whitened by the observation's noise shape: isotropic pixels, or across an edge.
  double reprojection_error_px(const Eigen::Vector3d& p_IR, const Frame& frame,
                               const Eigen::Vector2d& observed, const Eigen::Matrix2d& noise_shape,
                               bool right) const;
  // The landmark's observations in the window beyond outlier_px at its depth.
  int outlier_views(const Landmark& landmark) const;
  // The shape the outlier gates use for an observation of this noise shape.
  const Eigen::Matrix2d& gate_shape(const Eigen::Matrix2d& shape) const;
  Frame* frame(long id) const;  // null when not in the window

  SlidingWindowSettings settings_;
  const Registries& registries_;
  StereoRig rig_;
  Pose T_right_left_;
  ImuNoiseParameters noise_;
  std::deque<std::unique_ptr<Frame>> frames_;
  std::map<long, Landmark> landmarks_;
  std::set<long> rejected_features_;               // feature ids whose landmark was rejected
  std::map<long, Eigen::Vector2d> previous_left_;  // the last frame's left observations
  // The marginalisation prior: a record of settings_.prior's registered type
  // (a marginalization_prior) on prior_kept_, its cost made once.
  std::unique_ptr<ceres::CostFunction> prior_;
  std::vector<double*> prior_kept_;
  std::vector<StateKind> prior_kinds_;  // of prior_kept_
  // The odometer of the window's keyframes (IR path, m), and its reading at
  // the last corners the tag gate took.
  double path_m_ = 0.0, path_at_tags_m_ = 0.0;
  std::optional<Eigen::Vector3d> last_path_point_;
  TimeNs last_path_t_ = 0;
  // The window's shared states by kind name (is_shared_state_kind); map nodes and
  // their sized vectors keep their addresses, which the prior holds.
  struct WindowState {
    StateKind kind;
    std::vector<double> values;
  };
  std::map<std::string, WindowState> window_states_;
  double* window_state_block(const StateKind& kind);
  // Each family's configured loss scaled by its weight (null: squared loss).
  std::unique_ptr<ceres::LossFunction> imu_loss_, left_loss_, right_loss_, depth_loss_, prior_loss_;
  // Per measurement factor (settings_.measurement_factors): its type and loss.
  std::vector<std::shared_ptr<const FactorType>> measurement_types_;
  std::vector<std::unique_ptr<ceres::LossFunction>> measurement_losses_;
  struct PendingMeasurement {
    std::string source;
    TimeNs t = 0;
    std::vector<double> values;
  };
  std::deque<PendingMeasurement> pending_measurements_;  // by stamp
  long next_frame_id_ = 0;
  NavigationState last_good_;
  // The last keyframe judged ok: where a restart takes gravity and biases from.
  std::optional<NavigationState> last_healthy_;
  // The last healthy keyframe propagated by the IMU alone over the keyframes
  // since (at its biases): the restart's attitude, position and velocity.
  std::optional<NavigationState> healthy_propagated_;
  std::optional<TimeNs> last_restart_t_;
  double restart_velocity_sigma_ = kRestartVelocitySigma;  // the next restart's prior
  SvioHealthMonitor monitor_;
  SolveSignals solve_signals_;   // of the last window solve and outlier gate
  NavigationState first_start_;  // the state start() was first given
  bool restarting_ = false;
  bool restart_implausible_ = false;
  SlidingWindowStatistics statistics_;
};

}  // namespace fmc
