#include "graph/fusion/global_pose_graph.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "core/tag_map.hpp"
#include "graph/solver/factor_group_spec.hpp"

namespace fmc {
namespace {

constexpr TimeNs kSameStampNs = 1000;  // 1 us: a measurement this close shares the node
constexpr double kDefaultOdometryWeight = 0.1;
constexpr double kDefaultFixWeight = 0.9;

}  // namespace

struct GlobalPoseGraph::FactorSpec {
  std::string group;
  std::string type;
  std::string source;
  std::shared_ptr<const FactorType> factor;
  std::unique_ptr<WeightPolicy> policy;
  std::vector<double> sigma;
  int arity = 0;
};

FusionFactorRole fusion_factor_role(const FactorType& type) {
  const std::vector<StateKind> kinds = type.state_kinds();
  // One pose, then any shared states (a barometer's zero).
  if (!kinds.empty() && kinds[0] == StateKind::kPose &&
      std::all_of(kinds.begin() + 1, kinds.end(), is_shared_state_kind))
    return FusionFactorRole::kPoseMeasurement;
  if (kinds == std::vector<StateKind>{StateKind::kPose, StateKind::kPose} &&
      type.measurement_size() == 7)
    return FusionFactorRole::kOdometry;
  return FusionFactorRole::kNone;
}

FusionSettings read_fusion_settings(const ConfigNode& fusion) {
  FusionSettings s;
  s.odometry_source = fusion.get_or<std::string>("odometry_source", s.odometry_source);
  s.horizon_s = fusion.get_or<double>("horizon_s", s.horizon_s);
  s.solve_every = fusion.get_or<int>("solve_every", s.solve_every);
  s.transform_time_constant_s =
      fusion.get_or<double>("transform_time_constant_s", s.transform_time_constant_s);
  s.gravity_aligned = fusion.get_or<bool>("gravity_aligned", s.gravity_aligned);
  s.transform_from_fixes = fusion.get_or<bool>("transform_from_fixes", s.transform_from_fixes);
  s.max_association_gap_s = fusion.get_or<double>("max_association_gap_s", s.max_association_gap_s);
  if (const auto t = fusion.find("initial_T_world_IR"))
    s.initial_T_world_IR = read_xyz_quaternion(*t);
  if (const auto solver = fusion.find("solver")) s.solver = read_solver_settings(*solver);
  if (!(s.horizon_s > 0.0)) fusion["horizon_s"].fail("must be positive (seconds)");
  if (s.solve_every < 1) fusion["solve_every"].fail("must be at least 1");
  if (const auto gate = fusion.find("fix_gate")) {
    gate->expect_keys({"position_m", "tilt_deg", "growth_per_m", "after_fixes", "reopen_after"});
    auto& g = s.fix_gate;
    g.position_m = gate->get_or<double>("position_m", g.position_m);
    g.tilt_deg = gate->get_or<double>("tilt_deg", g.tilt_deg);
    if (!(g.tilt_deg >= 0.0 && g.tilt_deg < 180.0))
      (*gate)["tilt_deg"].fail("must be zero (off) or an angle under 180 degrees");
    g.growth_per_m = gate->get_or<double>("growth_per_m", g.growth_per_m);
    g.after_fixes = gate->get_or<int>("after_fixes", g.after_fixes);
    g.reopen_after = gate->get_or<int>("reopen_after", g.reopen_after);
    if (!(g.position_m >= 0.0)) (*gate)["position_m"].fail("must be zero (off) or positive");
    if (!(g.growth_per_m >= 0.0)) (*gate)["growth_per_m"].fail("must be zero or positive");
    if (g.after_fixes < 1) (*gate)["after_fixes"].fail("must be at least 1");
    if (g.reopen_after < 1) (*gate)["reopen_after"].fail("must be at least 1");
  }
  if (!(s.max_association_gap_s > 0.0))
    fusion["max_association_gap_s"].fail("must be positive (seconds)");
  s.restart_information_scale =
      fusion.get_or<double>("restart_information_scale", s.restart_information_scale);
  if (!(s.restart_information_scale > 0.0 && s.restart_information_scale <= 1.0))
    fusion["restart_information_scale"].fail("expected a share in (0, 1]");
  return s;
}

GlobalPoseGraph::GlobalPoseGraph(const ConfigNode& fusion, const Registries& registries)
    : registries_(registries) {
  fusion.expect_keys({"odometry_source", "horizon_s", "solve_every", "transform_time_constant_s",
                      "gravity_aligned", "transform_from_fixes", "fix_gate",
                      "max_association_gap_s", "initial_T_world_IR", "solver", "factors",
                      "restart_information_scale"});
  settings_ = read_fusion_settings(fusion);
  T_world_IR_ = settings_.initial_T_world_IR;

  for (const auto& entry : fusion["factors"].elements()) {
    FactorGroupSpec read = read_factor_group(entry, registries);
    auto spec = std::make_unique<FactorSpec>();
    spec->type = read.type;
    spec->factor = read.factor;
    spec->group = read.group;
    for (const auto& other : specs_) {
      if (other->group == spec->group) {
        entry.fail("two factors share the group name '" + spec->group +
                   "'; give one a distinct 'name'");
      }
    }
    const FusionFactorRole role = fusion_factor_role(*spec->factor);
    if (role == FusionFactorRole::kNone) {
      entry["type"].fail("factor type '" + spec->type +
                         "' does not fit the global pose graph, which takes factors on one pose "
                         "(at a stamp) or the 7-value relative pose between two consecutive poses");
    }
    spec->arity = role == FusionFactorRole::kOdometry ? 2 : 1;
    spec->source = !read.source.empty()
                       ? read.source
                       : (spec->arity == 2 ? settings_.odometry_source : std::string("atm"));
    if (spec->arity == 2 && spec->source != settings_.odometry_source) {
      entry["source"].fail("a factor between consecutive poses takes the odometry source '" +
                           settings_.odometry_source + "', not '" + spec->source + "'");
    }
    // The paper's weights (Eq. 23) unless given: 0.1 for odometry, 0.9 for fixes.
    spec->policy = read.policy ? std::move(read.policy)
                               : std::make_unique<FixedWeightPolicy>(
                                     spec->arity == 2 ? kDefaultOdometryWeight : kDefaultFixWeight);
    spec->sigma = read.sigma;
    FactorGroup group;
    group.name = spec->group;
    group.weight = spec->policy->weight();
    group.loss_yaml = read.loss_yaml;
    graph_.set_group(group);
    specs_.push_back(std::move(spec));
  }
  if (std::none_of(specs_.begin(), specs_.end(), [](const auto& s) { return s->arity == 2; })) {
    fusion["factors"].fail(
        "needs at least one factor between consecutive poses (e.g. relative_pose)");
  }
}

GlobalPoseGraph::~GlobalPoseGraph() = default;

bool GlobalPoseGraph::consumes(const std::string& source) const {
  return std::any_of(specs_.begin(), specs_.end(),
                     [&](const auto& s) { return s->source == source; });
}

std::vector<double> GlobalPoseGraph::sqrt_information(const FactorSpec& spec,
                                                      const Eigen::MatrixXd* covariance,
                                                      double covariance_scale,
                                                      const std::string& what) const {
  const int n = spec.factor->residual_size();
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  if (spec.policy->uses_measurement_covariance()) {
    if (covariance == nullptr) {
      throw Error("factor group '" + spec.group + "' uses weight policy 'covariance' but " + what +
                  " has no covariance (give a covariance sidecar)");
    }
    if (covariance->rows() != n || covariance->cols() != n) {
      throw Error(what + ": covariance is " + std::to_string(covariance->rows()) + "x" +
                  std::to_string(covariance->cols()) + ", factor '" + spec.type + "' needs " +
                  std::to_string(n) + "x" + std::to_string(n));
    }
    // S upper-triangular with S^T S = Sigma^-1: from the Cholesky factor of
    // Sigma^-1 = L L^T, S = L^T.
    const Eigen::MatrixXd information = (covariance_scale * *covariance).inverse();
    const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (information + information.transpose()));
    if (llt.info() != Eigen::Success) throw Error(what + ": covariance is not positive definite");
    S = llt.matrixU();
  } else {
    for (int i = 0; i < n; ++i) S(i, i) = 1.0 / spec.sigma[static_cast<std::size_t>(i)];
  }
  std::vector<double> out(static_cast<std::size_t>(n * n));
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) out[static_cast<std::size_t>(r * n + c)] = S(r, c);
  }
  return out;
}

StateKey GlobalPoseGraph::shared_state_key(const StateKind& kind) {
  const auto it = shared_states_.find(kind.name);
  if (it != shared_states_.end()) return it->second;
  // Keys from the top of the range, apart from the nodes' (counted from 0).
  const StateKey key = kSharedStateKeys + shared_states_.size();
  StateBlock block;
  block.kind = kind;
  block.values.assign(static_cast<std::size_t>(kind.parameter_size), 0.0);
  graph_.add_state(key, std::move(block));
  shared_states_.emplace(kind.name, key);
  return key;
}

StateKey GlobalPoseGraph::add_node(TimeNs t, const Pose& T_IR_body, bool from_odometry) {
  const StateKey key = next_key_++;
  StateBlock block;
  block.kind = StateKind::kPose;
  block.stamp = t;
  block.values.resize(kPoseParameterSize);
  pose_to_parameters(T_world_IR_ * T_IR_body, block.values.data());
  graph_.add_state(key, std::move(block));
  nodes_.push_back({t, key, T_IR_body, from_odometry});
  if (from_odometry) {
    ++stats_.odometry_nodes;
  } else {
    ++stats_.interpolated_nodes;
  }
  return key;
}

void GlobalPoseGraph::add_relative_factors(const Node& from, const Node& to,
                                           const Eigen::MatrixXd* covariance, double fraction) {
  const Pose delta = from.T_IR_body.inverse() * to.T_IR_body;
  std::vector<double> measurement(7);
  pose_to_parameters(delta, measurement.data());
  for (const auto& spec : specs_) {
    if (spec->arity != 2) continue;
    FactorRecord r;
    r.type = spec->type;
    r.source = spec->source;
    r.group = spec->group;
    r.stamp = to.t;
    r.keys = {from.key, to.key};
    r.measurement = measurement;
    // A motion split by an interpolated node keeps its share of the covariance.
    r.sqrt_information =
        sqrt_information(*spec, covariance, fraction, "odometry at " + format_seconds(to.t) + " s");
    if (relative_information_scale_ != 1.0) {
      for (double& v : r.sqrt_information) v *= std::sqrt(relative_information_scale_);
    }
    graph_.add_record(std::move(r));
  }
}

const GlobalPoseGraph::Node& GlobalPoseGraph::node_of(StateKey key) const {
  // Nodes are keyed in the order they were added (add_node).
  return nodes_.at(static_cast<std::size_t>(key - nodes_.front().key));
}

GlobalPoseGraph::Node& GlobalPoseGraph::node_of(StateKey key) {
  return const_cast<Node&>(std::as_const(*this).node_of(key));
}

bool GlobalPoseGraph::tilt_gated(const PendingMeasurement& m, StateKey key) const {
  const double limit_deg = settings_.fix_gate.tilt_deg;
  if (limit_deg <= 0.0 || !is_pose_fix(m)) return false;
  const Node& node = node_of(key);
  const Eigen::Quaterniond q_world_body = pose_from_parameters(m.values.data()).q.normalized();
  // Both z axes point up (against gravity), seen from the body.
  const Eigen::Vector3d up_fix = q_world_body.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_odometry = node.T_IR_body.q.conjugate() * Eigen::Vector3d::UnitZ();
  const double angle_deg =
      std::atan2(up_fix.cross(up_odometry).norm(), up_fix.dot(up_odometry)) * 180.0 / M_PI;
  return angle_deg > limit_deg;
}

bool GlobalPoseGraph::gated(const PendingMeasurement& m, StateKey key) {
  if (tilt_gated(m, key)) {
    ++stats_.measurements_tilt_gated;
    return true;
  }
  const auto& gate = settings_.fix_gate;
  if (gate.position_m <= 0.0 || !is_pose_fix(m) || !solved_once_) return false;
  if (fixes_accepted_ < gate.after_fixes) return false;
  const Node& node = node_of(key);
  const Eigen::Vector3d predicted = T_world_IR_ * node.T_IR_body.p;
  const Eigen::Vector3d measured(m.values[0], m.values[1], m.values[2]);
  const double limit = gate.position_m + gate.growth_per_m * (path_m_ - path_at_last_fix_m_);
  if ((measured - predicted).norm() <= limit || gated_in_a_row_ >= gate.reopen_after) {
    gated_in_a_row_ = 0;
    return false;
  }
  ++gated_in_a_row_;
  return true;
}

void GlobalPoseGraph::attach(const PendingMeasurement& m, StateKey key) {
  if (gated(m, key)) {
    ++stats_.measurements_gated;
    return;
  }
  bool used = false;
  for (const auto& spec : specs_) {
    if (spec->arity != 1 || spec->source != m.source) continue;
    const std::string what = "measurement '" + m.source + "' at " + format_seconds(m.t) + " s";
    if (static_cast<int>(m.values.size()) != spec->factor->measurement_size()) {
      throw Error(what + ": has " + std::to_string(m.values.size()) + " values, factor '" +
                  spec->type + "' takes " + std::to_string(spec->factor->measurement_size()));
    }
    FactorRecord r;
    r.type = spec->type;
    r.source = m.source;
    r.group = spec->group;
    r.stamp = m.t;
    r.keys = {key};
    const std::vector<StateKind> kinds = spec->factor->state_kinds();
    for (auto kind = kinds.begin() + 1; kind != kinds.end(); ++kind)
      r.keys.push_back(shared_state_key(*kind));
    r.measurement = m.values;
    r.sqrt_information =
        sqrt_information(*spec, m.covariance ? &*m.covariance : nullptr, 1.0, what);
    graph_.add_record(std::move(r));
    used = true;
  }
  if (used) {
    node_of(key).has_fix = true;
    ++stats_.measurements_attached;
    ++attached_since_solve_;
    if (is_pose_fix(m)) {
      ++fixes_accepted_;
      path_at_last_fix_m_ = path_m_;
    }
  } else {
    ++stats_.measurements_unused;
  }
}

const GlobalPoseGraph::Node* GlobalPoseGraph::nearest_node(TimeNs t) const {
  if (nodes_.empty()) return nullptr;
  const auto after = std::lower_bound(nodes_.begin(), nodes_.end(), t,
                                      [](const Node& n, TimeNs v) { return n.t < v; });
  const Node* best = nullptr;
  if (after != nodes_.end()) best = &*after;
  if (after != nodes_.begin()) {
    const Node* before = &*(after - 1);
    if (best == nullptr || t - before->t <= best->t - t) best = before;
  }
  return best;
}

void GlobalPoseGraph::add_measurement(const std::string& source, TimeNs t,
                                      const std::vector<double>& values,
                                      const Eigen::MatrixXd* covariance) {
  for (const double v : values) {
    if (!std::isfinite(v))
      throw Error("measurement '" + source + "' at " + format_seconds(t) +
                  " s has a non-finite value");
  }
  PendingMeasurement m{source, t, values, std::nullopt};
  if (covariance != nullptr) m.covariance = *covariance;
  if (!consumes(source)) {
    ++stats_.measurements_unused;
    return;
  }
  if (!nodes_.empty() && t <= nodes_.back().t) {
    // Arrived after odometry passed its stamp: the nearest node takes it.
    const Node* nearest = nearest_node(t);
    const TimeNs gap = std::abs(nearest->t - t);
    if (gap > seconds_to_ns(settings_.max_association_gap_s)) {
      ++stats_.measurements_unassociated;
      return;
    }
    if (gap > kSameStampNs) ++stats_.measurements_late;
    attach(m, nearest->key);
    maybe_solve(false);
    return;
  }
  const auto position =
      std::upper_bound(pending_.begin(), pending_.end(), t,
                       [](TimeNs v, const PendingMeasurement& p) { return v < p.t; });
  pending_.insert(position, std::move(m));
}

void GlobalPoseGraph::flush_pending(TimeNs t_new, const Pose& T_IR_new,
                                    const Eigen::MatrixXd* covariance,
                                    std::vector<PendingMeasurement>* attach_to_new) {
  const TimeNs max_gap = seconds_to_ns(settings_.max_association_gap_s);
  const TimeNs segment_start = nodes_.empty() ? t_new : nodes_.back().t;
  while (!pending_.empty() && pending_.front().t <= t_new) {
    PendingMeasurement m = std::move(pending_.front());
    pending_.pop_front();
    if (nodes_.empty()) {
      if (t_new - m.t <= max_gap) {
        attach_to_new->push_back(std::move(m));
      } else {
        ++stats_.measurements_unassociated;
      }
      continue;
    }
    const Node previous = nodes_.back();
    if (t_new - m.t <= kSameStampNs) {
      attach_to_new->push_back(std::move(m));
    } else if (m.t - previous.t <= kSameStampNs) {
      attach(m, previous.key);
    } else if (std::min(m.t - previous.t, t_new - m.t) > max_gap) {
      ++stats_.measurements_unassociated;  // inside an odometry gap: nothing to interpolate from
    } else {
      // A node of its own at the measurement stamp, interpolated from the odometry.
      const double alpha =
          static_cast<double>(m.t - previous.t) / static_cast<double>(t_new - previous.t);
      const StateKey key = add_node(m.t, interpolate(previous.T_IR_body, T_IR_new, alpha), false);
      const double share =
          static_cast<double>(m.t - previous.t) / static_cast<double>(t_new - segment_start);
      add_relative_factors(previous, nodes_.back(), covariance, share);
      attach(m, key);
    }
  }
}

void GlobalPoseGraph::add_odometry(TimeNs t, const Pose& T_IR_body,
                                   const Eigen::MatrixXd* covariance, bool after_restart) {
  if (!T_IR_body.p.allFinite() || !T_IR_body.q.coeffs().allFinite()) {
    throw Error("odometry at " + format_seconds(t) + " s has a non-finite pose");
  }
  if (!nodes_.empty() && t <= nodes_.back().t) {
    throw Error("odometry stamp " + format_seconds(t) + " s is not after the previous node (" +
                format_seconds(nodes_.back().t) + " s)");
  }
  path_m_ += nodes_.empty() ? 0.0 : (T_IR_body.p - nodes_.back().T_IR_body.p).norm();
  std::vector<PendingMeasurement> attach_to_new;
  const TimeNs previous_t = nodes_.empty() ? t : nodes_.back().t;
  relative_information_scale_ = after_restart ? settings_.restart_information_scale : 1.0;
  flush_pending(t, T_IR_body, covariance, &attach_to_new);
  const bool had_previous = !nodes_.empty();
  const StateKey key = add_node(t, T_IR_body, true);
  if (had_previous) {
    const Node& from = nodes_[nodes_.size() - 2];
    const double fraction =
        t > previous_t ? static_cast<double>(t - from.t) / static_cast<double>(t - previous_t)
                       : 1.0;
    add_relative_factors(from, nodes_.back(), covariance, fraction);
  }
  relative_information_scale_ = 1.0;
  for (const auto& m : attach_to_new) attach(m, key);
  maybe_solve(false);
  online_.push_back({t, T_world_IR_ * T_IR_body});
}

void GlobalPoseGraph::maybe_solve(bool force) {
  // Without new fixes a final solve cannot move anything; it still runs when a
  // snapshot is kept, so the saved graph holds the whole trajectory.
  const bool due = force ? (attached_since_solve_ > 0 || (solved_once_ && !snapshot_path_.empty()))
                         : attached_since_solve_ >= settings_.solve_every;
  if (!due) return;
  // Horizon: nodes older than horizon_s behind the newest are fixed for good.
  const TimeNs cutoff = nodes_.back().t - seconds_to_ns(settings_.horizon_s);
  while (first_free_node_ + 1 < nodes_.size() && nodes_[first_free_node_].t < cutoff) {
    graph_.state(nodes_[first_free_node_].key).constant = true;
    ++first_free_node_;
  }
  if (!snapshot_path_.empty()) graph_.save(snapshot_path_);
  SolverSettings solver = settings_.solver;
  const bool adaptive = std::any_of(specs_.begin(), specs_.end(), [](const auto& spec) {
    return spec->policy->wants_diagnostics();
  });
  solver.group_diagnostics = force || adaptive;
  solver.group_redundancy = adaptive;
  const SolveReport report = graph_.solve(registries_, solver);
  attached_since_solve_ = 0;
  ++stats_.solves;
  stats_.iterations += report.iterations;
  if (report.residual_blocks > 0 && !report.converged) ++stats_.unconverged_solves;
  stats_.solve_time_s += report.time_s;
  stats_.last_solve = report;
  if (!report.usable) return;
  solved_once_ = true;
  for (const auto& d : report.groups) {
    for (auto& spec : specs_) {
      if (spec->group == d.group && spec->policy->update(d)) {
        FactorGroup group = graph_.group(spec->group);
        group.weight = spec->policy->weight();
        graph_.set_group(group);
      }
    }
  }
  estimate_T_world_IR();
}

void GlobalPoseGraph::estimate_T_world_IR() {
  // Least squares over every free node: T_world_IR ~ T_world_k (T_IR_k)^-1,
  // weighted by recency so the transform follows the newest drift without
  // being read off a single pose.
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<double> weights;
  std::vector<const Node*> used;
  const double tau = settings_.transform_time_constant_s;
  const TimeNs newest = nodes_.back().t;
  const auto free_nodes = nodes_.begin() + static_cast<std::ptrdiff_t>(first_free_node_);
  const bool only_fixed =
      settings_.transform_from_fixes &&
      std::any_of(free_nodes, nodes_.end(), [](const Node& n) { return n.has_fix; });
  for (std::size_t i = first_free_node_; i < nodes_.size(); ++i) {
    const Node& n = nodes_[i];
    if (only_fixed && !n.has_fix) continue;
    const Pose T_world_k = pose_from_parameters(graph_.state(n.key).values.data());
    rotations.push_back(T_world_k.q * n.T_IR_body.q.conjugate());
    weights.push_back(tau > 0.0 ? std::exp(-ns_to_seconds(newest - n.t) / tau) : 1.0);
    used.push_back(&n);
  }
  if (used.empty()) return;
  Eigen::Quaterniond q = average_quaternions(rotations.data(), weights.data(), rotations.size());
  if (settings_.gravity_aligned) {
    // Keep the yaw about world z only: the rotation taking IR's x axis to its
    // horizontal direction in the world.
    const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX();
    q = Eigen::Quaterniond(Eigen::AngleAxisd(std::atan2(x.y(), x.x()), Eigen::Vector3d::UnitZ()));
  }
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double total = 0.0;
  for (std::size_t i = 0; i < used.size(); ++i) {
    const Pose T_world_k = pose_from_parameters(graph_.state(used[i]->key).values.data());
    p += weights[i] * (T_world_k.p - q * used[i]->T_IR_body.p);
    total += weights[i];
  }
  T_world_IR_ = Pose(p / total, q);
}

void GlobalPoseGraph::finish() {
  const TimeNs max_gap = seconds_to_ns(settings_.max_association_gap_s);
  while (!pending_.empty()) {
    const PendingMeasurement m = std::move(pending_.front());
    pending_.pop_front();
    if (!nodes_.empty() && m.t - nodes_.back().t <= max_gap) {
      if (m.t - nodes_.back().t > kSameStampNs) ++stats_.measurements_late;
      attach(m, nodes_.back().key);
    } else {
      ++stats_.measurements_unassociated;
    }
  }
  maybe_solve(true);
}

Pose GlobalPoseGraph::current_world_pose() const {
  return nodes_.empty() ? T_world_IR_ : T_world_IR_ * nodes_.back().T_IR_body;
}

Trajectory GlobalPoseGraph::trajectory() const {
  Trajectory out;
  out.reserve(nodes_.size());
  for (const auto& n : nodes_) {
    if (!n.from_odometry) continue;
    out.push_back({n.t, pose_from_parameters(graph_.state(n.key).values.data())});
  }
  return out;
}

}  // namespace fmc
