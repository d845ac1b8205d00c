// The weighted global pose graph of the paper (Sec. 3.4, Eq. 23-25): nodes are
// world poses x_k = (p_k^w, q_k^w) at the odometry stamps; odometry gives
// relative factors between consecutive nodes, tag fixes give absolute factors.
// Measurements are associated with the odometry by timestamp: a fix between
// two odometry stamps gets its own node, interpolated from the odometry.
//
// It runs as online: measurements arrive in time order, a solve follows each
// attached fix (or every N), and between fixes the latest T_world_IR carries
// the odometry into the world frame. Nodes older than the horizon are held
// fixed and factors among fixed nodes leave the problem, so cost stays bounded.
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/pose.hpp"
#include "graph/solver/factor_graph.hpp"

namespace fmc {

struct FusionSettings {
  std::string odometry_source = "svio";
  double horizon_s = 120.0;                 // nodes older than this (behind the newest) are fixed
  int solve_every = 1;                      // solve after this many attached measurements
  double transform_time_constant_s = 10.0;  // recency weighting of T_world_IR (<= 0: uniform)
  // T_world_IR from the free nodes that carry a fix only (all free nodes when
  // none does). The nodes between fixes hold only what the weak odometry chain
  // gives them: one bad fix at the start of a pass bends them (field bridge,
  // sunny, 208 s: the nodes of the 10 s before it 0.24 m down, while the 32
  // good fixes after it pin their own nodes), and the recency average of all
  // nodes carried that bend down the next leg.
  bool transform_from_fixes = false;
  // The odometry's IR frame is gravity aligned (Sec. 3.2.2) and so is a z-up
  // world: T_world_IR then has four degrees of freedom (yaw and position), and
  // the tags' roll and pitch noise (Case 3 at the take-off bundle: 0.6 deg
  // mean, 0.6 deg spread about the viewing direction's normal) stays out of
  // it. The shipped pipelines turn it on (configs/pipelines/defaults.yaml:
  // the four Table 5 flights' online APE 2.10 -> 1.91 m summed).
  bool gravity_aligned = false;
  // Innovation gate on pose fixes: once `after_fixes` fixes are in, a fix whose
  // position is farther than position_m + growth_per_m * (odometry path since
  // the last accepted fix) from the current online estimate is dropped (a
  // planar-ambiguity flip moves Case 3 fixes by metres); after `reopen_after`
  // drops in a row the next fix is taken whatever it says. position_m 0: off.
  // tilt_deg: a pose fix whose body vertical (world z in the body frame) is
  // more than this from the odometry's (IR z, gravity aligned) at its node is
  // dropped, from the first fix on and never reopened: neither frame's tilt
  // drifts, and a flip tilts a fix by tens of degrees (Case 3 on the sunny
  // S-shaped flight: good fixes within 1.1 deg, a 4.6 m flip 35 deg). Needs a
  // z-up world, as gravity_aligned does. 0: off.
  struct FixGate {
    double position_m = 0.0;
    double tilt_deg = 0.0;
    double growth_per_m = 0.02;
    int after_fixes = 3;
    int reopen_after = 10;
  } fix_gate;
  double max_association_gap_s = 0.1;  // farthest a measurement may be from odometry
  // The share of their information the odometry's relative factors keep
  // across a restart of SVIO's window (add_odometry's `after_restart`). The
  // restart's step carries what the window got wrong while it degraded, and
  // a chain bends so softly (its slowest mode ~ w (pi/N)^2 for N nodes) that
  // any share of information that still ties it spreads the step along it
  // (test TheChainIsNotTrustedAcrossAnOdometryRestart). The default is a
  // break in the chain that the next fix closes; 1 trusts it.
  double restart_information_scale = 1e-6;
  Pose initial_T_world_IR;  // used until the first solve
  SolverSettings solver;
};

struct FusionStats {
  int odometry_nodes = 0;
  int interpolated_nodes = 0;
  int odometry_duplicates = 0;  // repeated stamps skipped
  int measurements_attached = 0;
  int measurements_late = 0;          // attached to the nearest existing node
  int measurements_unassociated = 0;  // no odometry within the gap: dropped
  int measurements_unused = 0;        // no factor takes their source
  int measurements_gated = 0;         // dropped by the fix gate (either test)
  int measurements_tilt_gated = 0;    // of them, by the tilt test
  int solves = 0;
  int iterations = 0;          // Ceres iterations over all solves (each counts its 0th)
  int unconverged_solves = 0;  // ended by max_iterations or the time limit
  double solve_time_s = 0.0;
  SolveReport last_solve;
};

class GlobalPoseGraph {
 public:
  // `fusion` is the pipeline's `fusion:` map; registries must outlive this.
  GlobalPoseGraph(const ConfigNode& fusion, const Registries& registries);
  ~GlobalPoseGraph();

  // Odometry pose T_IR_body at t (strictly increasing). `covariance`, when
  // given, is that of the motion since the previous odometry pose.
  // `after_restart`: the odometry restarted between the previous pose and
  // this one (FusionSettings::restart_information_scale).
  void add_odometry(TimeNs t, const Pose& T_IR_body, const Eigen::MatrixXd* covariance = nullptr,
                    bool after_restart = false);

  // A measurement of a unary factor source (e.g. "atm": [p, q_xyzw]).
  void add_measurement(const std::string& source, TimeNs t, const std::vector<double>& values,
                       const Eigen::MatrixXd* covariance = nullptr);

  // Before every solve, write the graph to `path` (overwritten each time), so
  // the last solve can be replayed exactly (FactorGraph::load + solve).
  void set_graph_snapshot_path(std::string path) { snapshot_path_ = std::move(path); }

  // Counts an odometry sample skipped for repeating the previous stamp.
  void note_duplicate_odometry() { ++stats_.odometry_duplicates; }

  // Associates what is still pending and runs a last solve.
  void finish();

  const Pose& T_world_IR() const { return T_world_IR_; }
  // The latest odometry pose carried into the world frame.
  Pose current_world_pose() const;
  // Current estimates of the odometry nodes (the smoothed solution).
  Trajectory trajectory() const;
  // The pose output at each odometry stamp as it was computed online.
  const Trajectory& online_trajectory() const { return online_; }

  const FusionStats& stats() const { return stats_; }
  const FusionSettings& settings() const { return settings_; }
  const FactorGraph& graph() const { return graph_; }
  // Sources that some factor of the config consumes.
  bool consumes(const std::string& source) const;

 private:
  struct FactorSpec;
  struct PendingMeasurement {
    std::string source;
    TimeNs t;
    std::vector<double> values;
    std::optional<Eigen::MatrixXd> covariance;
  };
  struct Node {
    TimeNs t;
    StateKey key;
    Pose T_IR_body;
    bool from_odometry;
    bool has_fix = false;  // a unary factor is attached to it
  };

  StateKey add_node(TimeNs t, const Pose& T_IR_body, bool from_odometry);
  // The graph's one state of a shared kind (is_shared_state_kind), added at
  // zero on first use; never fixed by the horizon.
  StateKey shared_state_key(const StateKind& kind);
  static constexpr StateKey kSharedStateKeys = StateKey{1} << 62;
  std::map<std::string, StateKey> shared_states_;
  double relative_information_scale_ = 1.0;  // of the segment being added
  void add_relative_factors(const Node& from, const Node& to, const Eigen::MatrixXd* covariance,
                            double fraction);
  void attach(const PendingMeasurement& m, StateKey key);
  // A world pose [p, q_xyzw] (what the fix gate judges), not another unary measurement.
  static bool is_pose_fix(const PendingMeasurement& m) { return m.values.size() == 7; }
  bool gated(const PendingMeasurement& m, StateKey key);
  bool tilt_gated(const PendingMeasurement& m, StateKey key) const;
  const Node& node_of(StateKey key) const;
  Node& node_of(StateKey key);
  const Node* nearest_node(TimeNs t) const;
  void flush_pending(TimeNs t_new, const Pose& T_IR_new, const Eigen::MatrixXd* covariance,
                     std::vector<PendingMeasurement>* attach_to_new);
  void maybe_solve(bool force);
  void estimate_T_world_IR();
  std::vector<double> sqrt_information(const FactorSpec& spec, const Eigen::MatrixXd* covariance,
                                       double covariance_scale, const std::string& what) const;

  const Registries& registries_;
  FusionSettings settings_;
  std::vector<std::unique_ptr<FactorSpec>> specs_;
  FactorGraph graph_;
  std::vector<Node> nodes_;  // time order
  std::deque<PendingMeasurement> pending_;
  StateKey next_key_ = 0;
  std::size_t first_free_node_ = 0;  // nodes before this index are fixed (horizon)
  int attached_since_solve_ = 0;
  bool solved_once_ = false;
  double path_m_ = 0.0;              // odometry path length so far
  double path_at_last_fix_m_ = 0.0;  // ... when the last pose fix was accepted
  int fixes_accepted_ = 0;
  int gated_in_a_row_ = 0;
  Pose T_world_IR_;
  Trajectory online_;
  FusionStats stats_;
  std::string snapshot_path_;
};

FusionSettings read_fusion_settings(const ConfigNode& fusion);

// What a factor type can be in the global pose graph (the rule its
// constructor applies): a factor between consecutive poses (odometry, the
// 7-value relative pose), one on a single pose at a stamp, or neither.
enum class FusionFactorRole { kNone, kOdometry, kPoseMeasurement };
FusionFactorRole fusion_factor_role(const FactorType& type);

}  // namespace fmc
