// Tags inside the window (issue 32): the gate on each keyframe's corners of a
// factor on IR's world anchor (TagGateSettings), and the anchor's new start
// when SVIO has drifted since the last tags.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "factors/anchored_bundle_tag_factor.hpp"
#include "graph/solver/marginalization.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/svio/sliding_window_internals.hpp"

namespace fmc {
namespace {

// The upper `quantile` point of chi-square with `dof` degrees of freedom
// (Wilson and Hilferty's cube-root normal approximation; within 1 % from
// 8 dof on, a bundle's corners give 8 or more).
double chi_square_bound(double dof, double quantile) {
  // The standard normal's quantile by bisection on its distribution function.
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < quantile ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi), v = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - v + z * std::sqrt(v), 3.0);
}

}  // namespace

void SlidingWindowEstimator::gate_tag_corners(Frame* frame, std::size_t factor, std::size_t first) {
  const std::size_t corners = frame->measurements.size() - first;
  if (corners == 0) return;
  const bool had_anchor = window_states_.count(StateKind::kWorldAnchor.name) > 0;
  double* anchor = window_state_block(StateKind::kWorldAnchor);
  std::vector<Term> terms;
  for (std::size_t i = first; i < frame->measurements.size(); ++i)
    terms.push_back(measurement_term(frame, i));
  // The corners' chi-square at the keyframe's (predicted) pose and `at`.
  const auto chi_square = [&](double* at) {
    double sum = 0.0;
    Eigen::Vector2d r;
    for (const Term& t : terms) {
      const double* blocks[] = {frame->pose.data(), at};
      if (t.cost->num_residuals() != 2 || !t.cost->Evaluate(blocks, r.data(), nullptr))
        return std::numeric_limits<double>::infinity();
      sum += r.squaredNorm();
    }
    return sum;
  };
  const double bound =
      chi_square_bound(2.0 * static_cast<double>(corners), settings_.tag_gate.quantile);
  const auto take = [&] {
    ++statistics_.tag_keyframes_taken;
    path_at_tags_m_ = path_m_;
  };
  if (!settings_.tag_gate.enabled || (had_anchor && chi_square(anchor) <= bound)) {
    take();
    return;
  }
  // The anchor alone fitted to the corners, the keyframe's pose held.
  std::array<double, 4> fit{anchor[0], anchor[1], anchor[2], anchor[3]};
  std::array<double, 7> pose = frame->pose;
  {
    ProblemBuilder problem;
    problem.add_state(fit.data(), StateKind::kWorldAnchor);
    problem.add_state(pose.data(), StateKind::kPose, true);
    for (Term& t : terms) problem.add_cost(std::move(t.cost), {pose.data(), fit.data()}, t.loss);
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = 20;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem.problem(), &summary);
  }
  const Pose T_IR_imu = frame->T_IR_imu();
  const double moved_m = ((anchor_pose(fit) * T_IR_imu).p -
                          (anchor_pose({anchor[0], anchor[1], anchor[2], anchor[3]}) * T_IR_imu).p)
                             .norm();
  const double allowance = settings_.tag_gate.min_drift_m +
                           settings_.tag_gate.drift_fraction * (path_m_ - path_at_tags_m_);
  if (!had_anchor || moved_m <= allowance) {
    // SVIO has drifted (or this is the first tag): what the window held of
    // the anchor goes, the fit starts it again.
    if (had_anchor) {
      forget_anchor_in_prior();
      ++statistics_.tag_reanchors;
    }
    std::copy(fit.begin(), fit.end(), anchor);
    take();
    return;
  }
  // Farther than SVIO can have drifted: not the mapped bundle where it is.
  frame->measurements.resize(first);
  frame->dropped_factors.push_back(factor);
  statistics_.measurements_attached -= static_cast<long>(corners);
  ++statistics_.tag_keyframes_dropped;
}

void SlidingWindowEstimator::forget_anchor_in_prior() {
  const auto state = window_states_.find(StateKind::kWorldAnchor.name);
  if (!prior_ || state == window_states_.end()) return;
  double* const anchor = state->second.values.data();
  if (std::find(prior_kept_.begin(), prior_kept_.end(), anchor) == prior_kept_.end()) return;
  std::vector<MarginalizationBlock> blocks;
  bool keeps = false;
  for (std::size_t k = 0; k < prior_kept_.size(); ++k) {
    blocks.push_back({prior_kept_[k], prior_kinds_[k], prior_kept_[k] == anchor});
    keeps |= prior_kept_[k] != anchor;
  }
  if (!keeps) {
    prior_.reset();
    prior_kept_.clear();
    prior_kinds_.clear();
    return;
  }
  const std::vector<MarginalizationTerm> terms{{prior_.get(), prior_loss_.get(), prior_kept_}};
  set_prior(marginalize(terms, blocks), frames_.front()->t);
}

}  // namespace fmc
