#include "eval/trajectory_metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/error.hpp"

namespace fmc {

Alignment parse_alignment(const std::string& name) {
  if (name == "none") return Alignment::kNone;
  if (name == "se3") return Alignment::kSe3;
  if (name == "sim3") return Alignment::kSim3;
  if (name == "origin") return Alignment::kOrigin;
  throw ConfigError("unknown alignment '" + name + "' (valid: none, se3, sim3, origin)");
}

const char* to_string(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone:
      return "none";
    case Alignment::kSe3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
    case Alignment::kOrigin:
      return "origin";
  }
  return "?";
}

std::vector<std::pair<std::size_t, std::size_t>> associate(const Trajectory& reference,
                                                           const Trajectory& estimate,
                                                           double max_diff_s) {
  // evo: the second trajectory is "longer" only when strictly longer.
  const bool estimate_longer = estimate.size() > reference.size();
  const Trajectory& shorter = estimate_longer ? reference : estimate;
  const Trajectory& longer = estimate_longer ? estimate : reference;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (longer.empty()) return pairs;
  const TimeNs max_diff = seconds_to_ns(max_diff_s);
  for (std::size_t i = 0; i < shorter.size(); ++i) {
    const TimeNs stamp = shorter[i].t;
    // Nearest stamp in the sorted longer trajectory; lower index on ties
    // (numpy's argmin). Gaps are compared in integer nanoseconds.
    const auto after = std::lower_bound(longer.begin(), longer.end(), stamp,
                                        [](const StampedPose& s, TimeNs v) { return s.t < v; });
    std::size_t best = static_cast<std::size_t>(after - longer.begin());
    if (best == longer.size()) {
      best = longer.size() - 1;
    } else if (best > 0 && stamp - longer[best - 1].t <= longer[best].t - stamp) {
      best = best - 1;
    }
    const TimeNs gap = longer[best].t > stamp ? longer[best].t - stamp : stamp - longer[best].t;
    if (gap <= max_diff) pairs.emplace_back(estimate_longer ? i : best, estimate_longer ? best : i);
  }
  return pairs;
}

Similarity umeyama(const std::vector<Eigen::Vector3d>& source,
                   const std::vector<Eigen::Vector3d>& target, bool with_scale) {
  const std::size_t n = source.size();
  Eigen::Vector3d mean_x = Eigen::Vector3d::Zero(), mean_y = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mean_x += source[i];
    mean_y += target[i];
  }
  mean_x /= static_cast<double>(n);
  mean_y /= static_cast<double>(n);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double sigma_x = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    covariance += (target[i] - mean_y) * (source[i] - mean_x).transpose();
    sigma_x += (source[i] - mean_x).squaredNorm();
  }
  covariance /= static_cast<double>(n);
  sigma_x /= static_cast<double>(n);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
  Similarity sim;
  sim.R = svd.matrixU() * S * svd.matrixV().transpose();
  // Positions that do not spread (a hover, a stuck estimator) have no scale.
  if (with_scale && !(sigma_x > 1e-18))
    throw Error(
        "sim3 alignment: the estimated positions do not spread (all within 1e-9 m of "
        "their mean), so they have no scale; align with se3, origin or none");
  sim.scale = with_scale ? (svd.singularValues().asDiagonal() * S).trace() / sigma_x : 1.0;
  sim.t = mean_y - sim.scale * sim.R * mean_x;
  return sim;
}

ErrorStatistics compute_statistics(std::vector<double> errors) {
  ErrorStatistics s;
  s.count = errors.size();
  if (errors.empty()) return s;
  const double n = static_cast<double>(errors.size());
  double sum = 0.0, sum_sq = 0.0;
  for (const double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0.0;
  for (const double e : errors) var += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(var / n);
  std::sort(errors.begin(), errors.end());
  s.min = errors.front();
  s.max = errors.back();
  const std::size_t mid = errors.size() / 2;
  s.median = errors.size() % 2 == 1 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return s;
}

EvaluationResult evaluate(const Trajectory& reference, const Trajectory& estimate,
                          const EvaluationOptions& options) {
  // Stamps are nanoseconds in 64 bits: a gap past 1e9 s would overflow.
  if (!(options.t_max_diff_s >= 0.0 && options.t_max_diff_s <= 1e9))
    throw Error("t_max_diff " + std::to_string(options.t_max_diff_s) +
                " s: must be in [0, 1e9] seconds");
  const auto pairs = associate(reference, estimate, options.t_max_diff_s);
  const bool umeyama_alignment =
      options.alignment == Alignment::kSe3 || options.alignment == Alignment::kSim3;
  if (pairs.size() < (umeyama_alignment ? 3u : 1u)) {
    throw Error("only " + std::to_string(pairs.size()) +
                " pose pairs within t_max_diff = " + std::to_string(options.t_max_diff_s) +
                " s: do the stamps overlap (same clock, seconds)?");
  }
  EvaluationResult result;
  result.pairs = pairs.size();
  std::vector<Pose> ref, est;
  for (const auto& [i, j] : pairs) {
    ref.push_back(reference[i].pose);
    est.push_back(estimate[j].pose);
    result.stamps.push_back(estimate[j].t);
  }
  if (umeyama_alignment) {
    std::vector<Eigen::Vector3d> source, target;
    for (std::size_t k = 0; k < ref.size(); ++k) {
      source.push_back(est[k].p);
      target.push_back(ref[k].p);
    }
    result.alignment = umeyama(source, target, options.alignment == Alignment::kSim3);
  } else if (options.alignment == Alignment::kOrigin) {
    const Pose to_origin = ref.front() * est.front().inverse();
    result.alignment.R = to_origin.q.toRotationMatrix();
    result.alignment.t = to_origin.p;
  }
  const Eigen::Quaterniond q_align(result.alignment.R);
  for (auto& pose : est) pose = Pose(result.alignment.apply(pose.p), q_align * pose.q);

  for (std::size_t k = 0; k < ref.size(); ++k)
    result.ape_errors.push_back((ref[k].p - est[k].p).norm());
  result.ape = compute_statistics(result.ape_errors);
  for (std::size_t k = 1; k < ref.size(); ++k)
    result.path_length_m += (ref[k].p - ref[k - 1].p).norm();

  // RPE (evo_rpe, translation part, delta in frames, consecutive id pairs):
  // E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j).
  std::vector<double> rpe;
  const std::size_t delta = static_cast<std::size_t>(std::max(1, options.rpe_delta));
  for (std::size_t i = 0; i + delta < ref.size(); i += delta) {
    const Pose q_rel = ref[i].inverse() * ref[i + delta];
    const Pose p_rel = est[i].inverse() * est[i + delta];
    rpe.push_back((q_rel.inverse() * p_rel).p.norm());
  }
  result.rpe = compute_statistics(rpe);
  return result;
}

namespace {

std::string stats_json(const ErrorStatistics& s) {
  if (s.count == 0) return "null";  // no pairs (RPE over fewer poses than its delta)
  char buffer[512];
  std::snprintf(
      buffer, sizeof(buffer),
      "{\"rmse\": %.10g, \"mean\": %.10g, \"median\": %.10g, \"std\": %.10g, \"min\": %.10g, "
      "\"max\": %.10g, \"count\": %zu}",
      s.rmse, s.mean, s.median, s.std, s.min, s.max, s.count);
  return buffer;
}

}  // namespace

std::string to_json(const EvaluationResult& result, const EvaluationOptions& options) {
  std::ostringstream out;
  out.precision(10);
  out << "{\"ape\": " << stats_json(result.ape) << ", \"rpe\": " << stats_json(result.rpe)
      << ", \"pairs\": " << result.pairs << ", \"alignment\": \"" << to_string(options.alignment)
      << "\", \"t_max_diff_s\": " << options.t_max_diff_s
      << ", \"rpe_delta_frames\": " << options.rpe_delta
      << ", \"scale\": " << result.alignment.scale
      << ", \"path_length_m\": " << result.path_length_m << "}";
  return out.str();
}

std::string statistics_header() {
  char buffer[160];
  std::snprintf(buffer, sizeof(buffer), "%-22s %9s %9s %9s %9s %9s %9s", "", "RMSE (m)", "Mean (m)",
                "Median", "Std (m)", "Min (m)", "Max (m)");
  return buffer;
}

std::string format_statistics_row(const std::string& label, const ErrorStatistics& s) {
  char buffer[200];
  if (s.count == 0) {
    std::snprintf(buffer, sizeof(buffer), "%-22s %9s", label.c_str(), "no pairs");
    return buffer;
  }
  std::snprintf(buffer, sizeof(buffer), "%-22s %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f", label.c_str(),
                s.rmse, s.mean, s.median, s.std, s.min, s.max);
  return buffer;
}

}  // namespace fmc
