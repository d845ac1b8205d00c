// A factor graph as a store of states and factor records. A ceres::Problem is
// built from the records on each solve, so the same graph can be saved to a
// file and replayed exactly, or edited (records removed, groups re-weighted)
// for an ablation without touching code.
#pragma once

#include <ceres/loss_function.h>
#include <ceres/solver.h>

#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "factors/factor_record.hpp"
#include "factors/registries.hpp"

namespace fmc {

struct StateBlock {
  StateKind kind = StateKind::kPose;
  TimeNs stamp = 0;
  std::vector<double> values;  // parameter block (7 for a pose)
  bool constant = false;
};

// A factor group: the loss (as its YAML, e.g. "{type: huber, scale: 1}") and
// the group weight omega of Eq. 23 that scales the robustified cost.
struct FactorGroup {
  std::string name;
  std::string loss_yaml = "{type: trivial}";
  double weight = 1.0;
};

struct SolverSettings {
  int max_iterations = 20;
  double max_solver_time_s = 1e6;
  int num_threads = 1;
  std::string linear_solver = "sparse_normal_cholesky";
  std::string sparse_library = "suite_sparse";  // or eigen_sparse
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-10;
  // Levenberg-Marquardt's first radius; its damping is diag(J^T J) / radius.
  // Ceres' default 1e4 over-damps a long odometry chain, whose slowest mode
  // (the drift between two fixes) has an eigenvalue far below 1e-4 diag.
  double initial_trust_region_radius = 1e4;
  // Per-group cost and chi-square after the solve (one extra evaluation).
  bool group_diagnostics = true;
  // Also each group's redundancy (what adaptive weights need): exact up to
  // kExactRedundancyDimension free dimensions, else a Hutchinson estimate
  // from this many Rademacher probes drawn with `seed`.
  bool group_redundancy = false;
  int redundancy_probes = 32;
  unsigned long long seed = 1;
};

struct SolveReport {
  bool usable = false;
  bool converged = false;  // a tolerance ended it, not max_iterations or the time limit
  int iterations = 0;
  int residual_blocks = 0;
  int parameter_blocks = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double time_s = 0.0;
  std::string message;
  std::vector<GroupDiagnostics> groups;
};

class FactorGraph {
 public:
  void add_state(StateKey key, StateBlock block);
  bool has_state(StateKey key) const { return states_.count(key) != 0; }
  StateBlock& state(StateKey key);
  const StateBlock& state(StateKey key) const;
  const std::map<StateKey, StateBlock>& states() const { return states_; }

  void set_group(FactorGroup group);
  const FactorGroup& group(const std::string& name) const;
  const std::map<std::string, FactorGroup>& groups() const { return groups_; }

  // Appends a record; its type must be registered at solve time, its states
  // and group must exist now.
  void add_record(FactorRecord record);
  const std::vector<FactorRecord>& records() const { return records_; }
  std::vector<FactorRecord>& mutable_records() { return records_; }

  // Builds a problem from every record that touches at least one non-constant
  // state and solves it, writing the estimates back into the states.
  SolveReport solve(const Registries& registries, const SolverSettings& settings);

  // A text file of groups, states and records (17 significant digits), enough
  // to replay the solve bit for bit.
  void save(const std::string& path) const;
  // Reads a saved graph; its state kinds must be registered (built-in or a
  // loaded plugin's).
  static FactorGraph load(const std::string& path, const Registries& registries);

 private:
  std::map<StateKey, StateBlock> states_;
  std::map<std::string, FactorGroup> groups_;
  std::vector<FactorRecord> records_;
};

ceres::LinearSolverType parse_linear_solver(const std::string& name);
SolverSettings read_solver_settings(const ConfigNode& node);

}  // namespace fmc
