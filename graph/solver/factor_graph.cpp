#include "graph/solver/factor_graph.hpp"

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "core/error.hpp"
#include "core/output_file.hpp"
#include "core/pose_manifold.hpp"
#include "graph/solver/problem_builder.hpp"
#include "graph/solver/tangent_jacobian.hpp"

namespace fmc {
namespace {

// Each group's redundancy r_g = n_g - tr(H_gg), H = J N^-1 J^T the hat
// matrix of the whitened, weighted (and robustly corrected) Jacobian J at the
// solution, N = J^T J. Exact from a dense factorisation for small problems;
// else Hutchinson's estimate r_g = E[z^T (I - H_gg) z] over Rademacher z on the
// group's rows, whose spread sqrt(2 ||I - H_gg||_F^2 / K) <= sqrt(2 r_g / K) is
// small exactly where r_g is (K probes, one solve each).
std::map<std::string, double> group_redundancies(
    ceres::Problem& problem, const std::vector<double*>& free_blocks,
    const std::vector<std::pair<std::string, std::vector<ceres::ResidualBlockId>>>& groups,
    const SolverSettings& settings) {
  constexpr int kExactRedundancyDimension = 600;
  std::map<std::string, double> out;
  if (free_blocks.empty()) return out;
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = free_blocks;
  std::vector<std::pair<int, int>> rows;  // each group's residual rows [begin, end)
  int row = 0;
  for (const auto& [name, ids] : groups) {
    const int begin = row;
    for (const auto id : ids) {
      evaluate.residual_blocks.push_back(id);
      row += problem.GetCostFunctionForResidualBlock(id)->num_residuals();
    }
    rows.emplace_back(begin, row);
  }
  evaluate.apply_loss_function = true;
  const std::optional<RowMajorSparse> jacobian = tangent_jacobian(problem, evaluate);
  if (!jacobian) return out;
  const RowMajorSparse& J = *jacobian;
  const Eigen::SparseMatrix<double> N = Eigen::SparseMatrix<double>(J.transpose()) * J;
  std::vector<double> trace(groups.size(), 0.0);  // tr(H_gg)
  if (J.cols() <= kExactRedundancyDimension) {
    const Eigen::LDLT<Eigen::MatrixXd> ldlt{Eigen::MatrixXd(N)};
    if (ldlt.info() != Eigen::Success) return out;
    const Eigen::MatrixXd Jd(J);
    const Eigen::MatrixXd X = ldlt.solve(Jd.transpose());  // N^-1 J^T
    for (std::size_t g = 0; g < groups.size(); ++g)
      for (int r = rows[g].first; r < rows[g].second; ++r) trace[g] += Jd.row(r).dot(X.col(r));
  } else {
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(N);
    if (ldlt.info() != Eigen::Success) return out;
    std::mt19937_64 rng(settings.seed);
    std::bernoulli_distribution coin(0.5);
    const int probes = std::max(1, settings.redundancy_probes);
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const int n = rows[g].second - rows[g].first;
      const auto J_g = J.middleRows(rows[g].first, n);
      for (int k = 0; k < probes; ++k) {
        Eigen::VectorXd z(n);
        for (int i = 0; i < n; ++i) z[i] = coin(rng) ? 1.0 : -1.0;
        const Eigen::VectorXd y = ldlt.solve(Eigen::VectorXd(J_g.transpose() * z));
        trace[g] += z.dot(J_g * y) / probes;  // z^T H_gg z
      }
    }
  }
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const int n = rows[g].second - rows[g].first;
    out[groups[g].first] = std::clamp(n - trace[g], 0.0, static_cast<double>(n));
  }
  return out;
}

// One group's loss for the problem: the configured loss scaled by omega.
struct GroupLoss {
  std::unique_ptr<ceres::LossFunctionWrapper> loss;
  std::vector<ceres::ResidualBlockId> blocks;
};

}  // namespace

void FactorGraph::add_state(StateKey key, StateBlock block) {
  if (static_cast<int>(block.values.size()) != block.kind.parameter_size) {
    throw Error("state " + std::to_string(key) + ": expected " +
                std::to_string(block.kind.parameter_size) + " values");
  }
  if (!states_.emplace(key, std::move(block)).second) {
    throw Error("state " + std::to_string(key) + " added twice");
  }
}

StateBlock& FactorGraph::state(StateKey key) {
  const auto it = states_.find(key);
  if (it == states_.end()) throw Error("unknown state " + std::to_string(key));
  return it->second;
}

const StateBlock& FactorGraph::state(StateKey key) const {
  const auto it = states_.find(key);
  if (it == states_.end()) throw Error("unknown state " + std::to_string(key));
  return it->second;
}

void FactorGraph::set_group(FactorGroup group) {
  std::string name = group.name;
  groups_[name] = std::move(group);
}

const FactorGroup& FactorGraph::group(const std::string& name) const {
  const auto it = groups_.find(name);
  if (it == groups_.end()) throw Error("unknown factor group '" + name + "'");
  return it->second;
}

void FactorGraph::add_record(FactorRecord record) {
  for (const StateKey key : record.keys) {
    if (!has_state(key))
      throw Error("record '" + record.type + "' refers to unknown state " + std::to_string(key));
  }
  if (groups_.count(record.group) == 0)
    throw Error("record '" + record.type + "' in unknown group '" + record.group + "'");
  records_.push_back(std::move(record));
}

SolveReport FactorGraph::solve(const Registries& registries, const SolverSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  ProblemBuilder builder;
  ceres::Problem& problem = builder.problem();

  std::map<std::string, GroupLoss> losses;
  for (const auto& [name, group] : groups_) {
    const ConfigNode loss_node = ConfigNode::parse(group.loss_yaml, "group '" + name + "' loss");
    std::unique_ptr<ceres::LossFunction> base = registries.create_loss(loss_node);
    // ScaledLoss with a null base is omega * s; Ceres takes ownership of base.
    auto* scaled = new ceres::ScaledLoss(base.release(), group.weight, ceres::TAKE_OWNERSHIP);
    losses[name].loss = std::make_unique<ceres::LossFunctionWrapper>(scaled, ceres::TAKE_OWNERSHIP);
  }

  std::vector<double*> blocks;
  std::vector<double*> free_blocks;  // in the order added (deterministic)
  for (const auto& record : records_) {
    bool any_free = false;
    for (const StateKey key : record.keys) any_free = any_free || !state(key).constant;
    if (!any_free) continue;
    blocks.clear();
    for (const StateKey key : record.keys) {
      StateBlock& s = state(key);
      blocks.push_back(s.values.data());
      if (builder.add_state(s.values.data(), s.kind, s.constant) && !s.constant)
        free_blocks.push_back(s.values.data());
    }
    GroupLoss& group_loss = losses.at(record.group);
    group_loss.blocks.push_back(builder.add_factor(*registries.factors.at(record.type).value,
                                                   record, blocks, group_loss.loss.get()));
  }

  SolveReport report;
  report.residual_blocks = problem.NumResidualBlocks();
  report.parameter_blocks = problem.NumParameterBlocks();
  if (report.residual_blocks == 0) {
    report.message = "nothing to solve";
    return report;
  }

  ceres::Solver::Options options;
  options.max_num_iterations = settings.max_iterations;
  options.max_solver_time_in_seconds = settings.max_solver_time_s;
  options.num_threads = settings.num_threads;
  options.linear_solver_type = parse_linear_solver(settings.linear_solver);
  options.function_tolerance = settings.function_tolerance;
  options.gradient_tolerance = settings.gradient_tolerance;
  options.parameter_tolerance = settings.parameter_tolerance;
  options.initial_trust_region_radius = settings.initial_trust_region_radius;
  options.logging_type = ceres::SILENT;
  if (settings.sparse_library == "eigen_sparse") {
    options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  } else if (settings.sparse_library == "suite_sparse") {
    options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else {
    throw ConfigError("unknown sparse library '" + settings.sparse_library +
                      "' (valid: suite_sparse, eigen_sparse)");
  }
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  report.usable = summary.IsSolutionUsable();
  report.converged = summary.termination_type == ceres::CONVERGENCE;
  report.iterations = static_cast<int>(summary.iterations.size());
  report.initial_cost = summary.initial_cost;
  report.final_cost = summary.final_cost;
  report.message = summary.BriefReport();

  // Per-group diagnostics: weighted robust cost and unweighted chi-square.
  std::map<std::string, double> redundancy;
  if (settings.group_diagnostics && settings.group_redundancy) {
    std::vector<std::pair<std::string, std::vector<ceres::ResidualBlockId>>> groups;
    for (const auto& [name, group_loss] : losses)
      if (!group_loss.blocks.empty()) groups.emplace_back(name, group_loss.blocks);
    redundancy = group_redundancies(problem, free_blocks, groups, settings);
  }
  for (auto& [name, group_loss] : losses) {
    if (group_loss.blocks.empty() || !settings.group_diagnostics) continue;
    GroupDiagnostics d;
    d.group = name;
    d.residual_blocks = static_cast<int>(group_loss.blocks.size());
    if (const auto it = redundancy.find(name); it != redundancy.end()) d.redundancy = it->second;
    ceres::Problem::EvaluateOptions evaluate;
    evaluate.residual_blocks = group_loss.blocks;
    evaluate.apply_loss_function = false;
    std::vector<double> residuals;
    problem.Evaluate(evaluate, nullptr, &residuals, nullptr, nullptr);
    d.residual_dimension = static_cast<int>(residuals.size());
    // Blocks of one group share a residual size; apply the group's loss to
    // each block's squared norm (Ceres' cost convention: 1/2 sum rho).
    const std::size_t block_size = residuals.size() / group_loss.blocks.size();
    for (std::size_t b = 0; b < group_loss.blocks.size(); ++b) {
      double squared = 0.0;
      for (std::size_t i = 0; i < block_size; ++i)
        squared += residuals[b * block_size + i] * residuals[b * block_size + i];
      double rho[3];
      group_loss.loss->Evaluate(squared, rho);
      d.chi_square += squared;
      d.weighted_cost += 0.5 * rho[0];
    }
    report.groups.push_back(d);
  }
  // Renormalise quaternions so stored estimates stay unit length.
  for (auto& [key, s] : states_) {
    if (s.kind == StateKind::kPose) {
      Eigen::Map<Eigen::Vector4d> q(s.values.data() + 3);
      q.normalize();
    }
  }
  report.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

void FactorGraph::save(const std::string& path) const {
  std::ofstream out = open_output(path);
  out.precision(17);
  // v2 ends with `end GROUPS STATES RECORDS`, so a cut file is told from a
  // small one.
  out << "# fmc-svil factor graph v2\n";
  for (const auto& [name, g] : groups_)
    out << "group " << name << " " << g.weight << " " << g.loss_yaml << "\n";
  for (const auto& [key, s] : states_) {
    out << "state " << key << " " << s.kind.name << " " << s.stamp << " " << (s.constant ? 1 : 0);
    for (const double v : s.values) out << " " << v;
    out << "\n";
  }
  for (const auto& r : records_) {
    out << "record " << r.type << " " << r.source << " " << r.group << " " << r.stamp << " "
        << r.weight << " " << r.keys.size();
    for (const StateKey k : r.keys) out << " " << k;
    out << " " << r.measurement.size();
    for (const double v : r.measurement) out << " " << v;
    out << " " << r.sqrt_information.size();
    for (const double v : r.sqrt_information) out << " " << v;
    out << "\n";
  }
  out << "end " << groups_.size() << " " << states_.size() << " " << records_.size() << "\n";
  check_output(out, path);
}

FactorGraph FactorGraph::load(const std::string& path, const Registries& registries) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  FactorGraph graph;
  std::string text;
  bool versioned = false, ended = false;
  int line = 1;
  for (; std::getline(in, text); ++line) {
    if (text.rfind("# fmc-svil factor graph v", 0) == 0 && line == 1)
      versioned = text != "# fmc-svil factor graph v1";  // v1 has no end line
    if (text.empty() || text[0] == '#') continue;
    if (ended) throw InputError(path + ":" + std::to_string(line) + ": a line after 'end'");
    const std::string where = path + ":" + std::to_string(line);
    std::istringstream fields(text);
    std::string tag;
    fields >> tag;
    const auto read_vector = [&](std::vector<double>* out) {
      std::size_t n = 0;
      if (!(fields >> n) || n > 10000) throw InputError(where + ": bad vector length");
      out->resize(n);
      for (auto& v : *out) {
        if (!(fields >> v))
          throw InputError(where + ": expected " + std::to_string(n) + " numbers");
      }
    };
    try {
      if (tag == "group") {
        FactorGroup g;
        if (!(fields >> g.name >> g.weight))
          throw InputError(where + ": expected 'group NAME WEIGHT LOSS'");
        std::getline(fields, g.loss_yaml);
        graph.set_group(g);
      } else if (tag == "state") {
        StateKey key = 0;
        std::string kind;
        StateBlock s;
        int constant = 0;
        if (!(fields >> key >> kind >> s.stamp >> constant))
          throw InputError(where + ": expected 'state KEY KIND STAMP CONSTANT VALUES'");
        if (!registries.state_kinds.contains(kind))
          throw InputError(where + ": unknown state kind '" + kind +
                           "' (known: " + registries.state_kinds.joined_names() +
                           "; a plugin's kind needs its plugin loaded)");
        s.kind = registries.state_kinds.at(kind).value;
        s.constant = constant != 0;
        s.values.resize(static_cast<std::size_t>(s.kind.parameter_size));
        for (auto& v : s.values) {
          if (!(fields >> v)) throw InputError(where + ": too few state values");
        }
        graph.add_state(key, s);
      } else if (tag == "record") {
        FactorRecord r;
        std::size_t n_keys = 0;
        if (!(fields >> r.type >> r.source >> r.group >> r.stamp >> r.weight >> n_keys) ||
            n_keys > 64) {
          throw InputError(where + ": expected 'record TYPE SOURCE GROUP STAMP WEIGHT NKEYS ...'");
        }
        r.keys.resize(n_keys);
        for (auto& k : r.keys) {
          if (!(fields >> k)) throw InputError(where + ": too few keys");
        }
        read_vector(&r.measurement);
        read_vector(&r.sqrt_information);
        graph.add_record(r);
      } else if (tag == "end") {
        std::size_t groups = 0, states = 0, records = 0;
        if (!(fields >> groups >> states >> records))
          throw InputError(where + ": expected 'end GROUPS STATES RECORDS'");
        if (groups != graph.groups_.size() || states != graph.states_.size() ||
            records != graph.records_.size())
          throw InputError(where + ": the end line counts " + std::to_string(groups) + " groups, " +
                           std::to_string(states) + " states and " + std::to_string(records) +
                           " records, the file holds " + std::to_string(graph.groups_.size()) +
                           ", " + std::to_string(graph.states_.size()) + " and " +
                           std::to_string(graph.records_.size()));
        ended = true;
      } else {
        throw InputError(where + ": unknown line type '" + tag + "'");
      }
    } catch (const InputError&) {
      throw;
    } catch (const Error& e) {
      throw InputError(where + ": " + e.what());
    }
  }
  if (versioned && !ended)
    throw InputError(path + ": truncated graph (no 'end' line after line " +
                     std::to_string(line - 1) + ")");
  return graph;
}

ceres::LinearSolverType parse_linear_solver(const std::string& name) {
  if (name == "sparse_normal_cholesky") return ceres::SPARSE_NORMAL_CHOLESKY;
  if (name == "dense_qr") return ceres::DENSE_QR;
  if (name == "dense_normal_cholesky") return ceres::DENSE_NORMAL_CHOLESKY;
  if (name == "dense_schur") return ceres::DENSE_SCHUR;
  if (name == "sparse_schur") return ceres::SPARSE_SCHUR;
  if (name == "iterative_schur") return ceres::ITERATIVE_SCHUR;
  if (name == "cgnr") return ceres::CGNR;
  throw ConfigError(
      "unknown linear solver '" + name +
      "' (valid: sparse_normal_cholesky, dense_qr, dense_normal_cholesky, dense_schur, "
      "sparse_schur, iterative_schur, cgnr)");
}

SolverSettings read_solver_settings(const ConfigNode& node) {
  node.expect_keys({"max_iterations", "max_solver_time_s", "num_threads", "linear_solver",
                    "function_tolerance", "gradient_tolerance", "parameter_tolerance",
                    "sparse_library", "redundancy_probes", "initial_trust_region_radius"});
  SolverSettings s;
  s.max_iterations = node.get_or<int>("max_iterations", s.max_iterations);
  s.max_solver_time_s = node.get_or<double>("max_solver_time_s", s.max_solver_time_s);
  s.num_threads = node.get_or<int>("num_threads", s.num_threads);
  s.linear_solver = node.get_or<std::string>("linear_solver", s.linear_solver);
  s.sparse_library = node.get_or<std::string>("sparse_library", s.sparse_library);
  if (s.sparse_library != "suite_sparse" && s.sparse_library != "eigen_sparse") {
    node["sparse_library"].fail("expected suite_sparse or eigen_sparse");
  }
  s.function_tolerance = node.get_or<double>("function_tolerance", s.function_tolerance);
  s.gradient_tolerance = node.get_or<double>("gradient_tolerance", s.gradient_tolerance);
  s.parameter_tolerance = node.get_or<double>("parameter_tolerance", s.parameter_tolerance);
  s.redundancy_probes = node.get_or<int>("redundancy_probes", s.redundancy_probes);
  s.initial_trust_region_radius =
      node.get_or<double>("initial_trust_region_radius", s.initial_trust_region_radius);
  if (!(s.initial_trust_region_radius > 0.0))
    node["initial_trust_region_radius"].fail("must be positive");
  if (s.redundancy_probes < 1) node["redundancy_probes"].fail("must be at least 1");
  if (s.max_iterations <= 0) node["max_iterations"].fail("must be positive");
  if (s.num_threads <= 0) node["num_threads"].fail("must be positive");
  try {
    parse_linear_solver(s.linear_solver);
  } catch (const ConfigError& e) {
    node["linear_solver"].fail(e.what());
  }
  return s;
}

}  // namespace fmc
