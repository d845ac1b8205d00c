// Trajectory evaluation with evo's definitions (evo_ape / evo_rpe):
// association by nearest stamp within t_max_diff, Umeyama SE(3)/Sim(3) or
// origin alignment, and translation-error statistics over the pairs.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "core/pose.hpp"

namespace fmc {

enum class Alignment { kNone, kSe3, kSim3, kOrigin };

Alignment parse_alignment(const std::string& name);
const char* to_string(Alignment alignment);

// For each stamp of the shorter trajectory, the nearest stamp of the other
// (first on ties); the pair is kept when the gap is at most max_diff_s.
// Returns (reference index, estimate index) pairs.
std::vector<std::pair<std::size_t, std::size_t>> associate(const Trajectory& reference,
                                                           const Trajectory& estimate,
                                                           double max_diff_s);

struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
};

// Umeyama's least-squares similarity taking `source` points onto `target`.
Similarity umeyama(const std::vector<Eigen::Vector3d>& source,
                   const std::vector<Eigen::Vector3d>& target, bool with_scale);

struct ErrorStatistics {
  double rmse = 0.0, mean = 0.0, median = 0.0, std = 0.0, min = 0.0, max = 0.0;
  std::size_t count = 0;
};

// numpy semantics: std is the population standard deviation, median averages
// the two middle values of an even count.
ErrorStatistics compute_statistics(std::vector<double> errors);

struct EvaluationOptions {
  Alignment alignment = Alignment::kNone;
  double t_max_diff_s = 0.01;
  int rpe_delta = 1;  // frames between RPE pairs
};

struct EvaluationResult {
  std::size_t pairs = 0;
  Similarity alignment;
  ErrorStatistics ape;
  ErrorStatistics rpe;
  std::vector<double> ape_errors;  // per associated pair
  std::vector<TimeNs> stamps;      // estimate stamp of each pair
  double path_length_m = 0.0;      // of the associated reference
};

// Throws fmc::Error when fewer than two (three for SE(3)/Sim(3)) pairs match.
EvaluationResult evaluate(const Trajectory& reference, const Trajectory& estimate,
                          const EvaluationOptions& options);

// {"ape": {...}, "rpe": {...}, "pairs": N, "alignment": "...", ...}
std::string to_json(const EvaluationResult& result, const EvaluationOptions& options);

// Table rows in the paper's Table 5 columns (RMSE, Mean, Median, Std, Min, Max).
std::string format_statistics_row(const std::string& label, const ErrorStatistics& s);
std::string statistics_header();

}  // namespace fmc
