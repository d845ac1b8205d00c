// The window solve (Schur complement over the landmarks), the gauge it
// holds, and the oldest keyframe's marginalisation into the prior.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "graph/solver/marginalization.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/svio/sliding_window_internals.hpp"

namespace fmc {

using window_internal::kMinInverseDepth;
using window_internal::make_record;

void SlidingWindowEstimator::solve_window() {
  Problem p;
  for (std::size_t k = 0; k < frames_.size(); ++k) {
    // Without a prior the first pose fixes the gauge (position and yaw).
    p.add_frame(frames_[k].get(), k == 0 && !(prior_ && settings_.prior.enabled), false);
  }
  for (std::size_t k = 1; k < frames_.size(); ++k) {
    if (auto term = imu_term(frames_[k - 1].get(), frames_[k].get())) p.add(std::move(*term));
  }
  for (const auto& f : frames_) {
    attach_measurements(f.get());
    for (Term& t : measurement_terms(f.get())) p.add(std::move(t));
  }
  // Ceres orders the blocks of an elimination group by their addresses (a
  // std::set of pointers), and so the order of the Schur complement's sums.
  // The depths are solved in one array in landmark id order and each frame's
  // blocks form a group of their own, in window order: the same sums whatever
  // the heap's layout, which other threads' allocations (the tag detectors
  // beside SVIO) change from run to run.
  auto owned_ordering = std::make_unique<ceres::ParameterBlockOrdering>();
  std::vector<Landmark*> solved;
  for (auto& [id, l] : landmarks_) {
    if (l.initialized && l.other_frames() >= 1) solved.push_back(&l);
  }
  std::vector<double> depths(solved.size());
  for (std::size_t i = 0; i < solved.size(); ++i) {
    depths[i] = solved[i]->inverse_depth;
    solved[i]->depth_block = &depths[i];
  }
  // The solved depths go back to the landmarks on every way out.
  struct DepthStaging {
    const std::vector<Landmark*>& solved;
    const std::vector<double>& depths;
    ~DepthStaging() {
      for (std::size_t i = 0; i < solved.size(); ++i) {
        solved[i]->inverse_depth = depths[i];
        solved[i]->depth_block = nullptr;
      }
    }
  } const staging{solved, depths};
  int near = 0;
  for (Landmark* l : solved) {
    std::vector<Term> terms = visual_terms(l);
    bool ties_frames = false;
    for (const Term& t : terms) ties_frames |= t.blocks.size() > 1;
    if (!ties_frames) continue;
    for (Term& t : terms) p.add(std::move(t));
    // Inverse depth stays positive: a point may recede to 1 km, not behind.
    p.problem.SetParameterLowerBound(l->depth(), 0, kMinInverseDepth);
    owned_ordering->AddElementToGroup(l->depth(), 0);
    ++p.landmarks;
    near += 1.0 / l->inverse_depth < settings_.health.near_depth_m;
  }
  solve_signals_ = {};
  solve_signals_.window_landmarks = p.landmarks;
  solve_signals_.near_landmarks = near;
  if (prior_ && settings_.prior.enabled) {
    p.builder.add_shared_cost(*prior_, prior_kept_, prior_loss_.get());
  }
  if (p.problem.NumResidualBlocks() == 0) return;
  ceres::Solver::Options options;
  if (p.landmarks > 0) {
    int group = 1;
    for (const auto& f : frames_) {
      owned_ordering->AddElementToGroup(f->pose.data(), group++);
      owned_ordering->AddElementToGroup(f->speed_bias.data(), group++);
    }
    // The window states last, each in a group of its own (by kind name).
    for (auto& [name, state] : window_states_) {
      if (p.problem.HasParameterBlock(state.values.data()))
        owned_ordering->AddElementToGroup(state.values.data(), group++);
    }
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.linear_solver_ordering.reset(owned_ordering.release());
  } else {
    options.linear_solver_type = ceres::DENSE_QR;
  }
  options.max_num_iterations = settings_.max_iterations;
  options.max_solver_time_in_seconds = settings_.max_solver_time_s;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  const Pose oldest_before = frames_.front()->T_IR_imu();
  ceres::Solver::Summary summary;
  ceres::Solve(options, &p.problem, &summary);
  statistics_.solver_iterations += static_cast<long>(summary.iterations.size());
  // A measurement of the pose (an altitude, a position) makes its directions
  // observable: the window is not moved back along them. Nor is a window
  // holding IR's world anchor (tags inside it): its prior holds the anchor
  // and the poses together, and a move of the poses alone would fight it.
  if (prior_ && settings_.prior.enabled && !poses_measured() &&
      window_states_.count(StateKind::kWorldAnchor.name) == 0)
    hold_gauge(oldest_before);
  ++statistics_.window_solves;
  // Repropagate preintegrations whose biases moved far from their
  // linearisation point (first-order correction no longer good).
  for (std::size_t k = 1; k < frames_.size(); ++k) {
    auto& pre = frames_[k]->preintegration;
    if (!pre) continue;
    const NavigationState s = frames_[k - 1]->state();
    if ((s.accel_bias - pre->accel_bias()).norm() > 0.1 ||
        (s.gyro_bias - pre->gyro_bias()).norm() > 0.01)
      pre->repropagate(s.accel_bias, s.gyro_bias);
  }
}

void SlidingWindowEstimator::hold_gauge(const Pose& oldest_before) {
  // Position and yaw are unobservable in visual-inertial odometry: the solve
  // may move the whole window along them. Undo that motion (as VINS-Mono
  // does): the rotation about gravity closest to R_before R_after^T, and the
  // translation, that put the oldest keyframe back where it was.
  const Pose oldest_after = frames_.front()->T_IR_imu();
  const Eigen::Matrix3d D =
      oldest_before.q.toRotationMatrix() * oldest_after.q.toRotationMatrix().transpose();
  const double yaw = std::atan2(D(1, 0) - D(0, 1), D(0, 0) + D(1, 1));
  const Eigen::Quaterniond R_fix(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  for (const auto& f : frames_) {
    NavigationState s = f->state();
    s.T_IR_imu.p = R_fix * (s.T_IR_imu.p - oldest_after.p) + oldest_before.p;
    s.T_IR_imu.q = (R_fix * s.T_IR_imu.q).normalized();
    s.v_IR = R_fix * s.v_IR;
    f->set(s);
  }
}

void SlidingWindowEstimator::set_prior(Marginalization marginalization, TimeNs stamp) {
  prior_.reset();
  prior_kept_.clear();
  prior_kinds_.clear();
  if (marginalization.measurement.residual.size() == 0) return;
  FactorRecord record =
      make_record(settings_.prior, stamp, marginalization.measurement.encode(), {1.0});
  for (std::size_t k = 0; k < marginalization.kept.size(); ++k) record.keys.push_back(k);
  prior_ = registries_.factors.at(settings_.prior.type)
               .value->create_cost_on(record, marginalization.kinds);
  prior_kept_ = std::move(marginalization.kept);
  prior_kinds_ = std::move(marginalization.kinds);
}

void SlidingWindowEstimator::marginalize_oldest() {
  Frame* oldest = frames_.front().get();
  const bool use_prior = settings_.prior.enabled;
  if (use_prior) {
    std::vector<Term> terms;
    if (frames_.size() > 1) {
      if (auto term = imu_term(oldest, frames_[1].get())) terms.push_back(std::move(*term));
    }
    for (Term& t : measurement_terms(oldest)) terms.push_back(std::move(t));
    // Every block a term uses: frame states (the oldest frame's dropped), the
    // window states (kept) and the inverse depths of its landmarks (dropped).
    std::map<double*, MarginalizationBlock> frame_blocks;  // and the window states (kept)
    for (const auto& f : frames_) {
      frame_blocks[f->pose.data()] = {f->pose.data(), StateKind::kPose, f.get() == oldest};
      frame_blocks[f->speed_bias.data()] = {f->speed_bias.data(), StateKind::kSpeedBias,
                                            f.get() == oldest};
    }
    for (auto& [name, state] : window_states_)
      frame_blocks[state.values.data()] = {state.values.data(), state.kind, false};
    std::vector<MarginalizationBlock> blocks;
    std::map<double*, bool> listed;
    auto list = [&](double* values) {
      if (!listed.emplace(values, true).second) return;
      const auto it = frame_blocks.find(values);
      blocks.push_back(it == frame_blocks.end()
                           ? MarginalizationBlock{values, StateKind::kInverseDepth, true}
                           : it->second);
    };
    for (auto& [id, l] : landmarks_) {
      if (l.anchor != oldest->id || !l.initialized || l.other_frames() < 1) continue;
      for (Term& t : visual_terms(&l)) {
        // Only factors that can be evaluated at the estimate (point in front).
        std::vector<double> r(static_cast<std::size_t>(t.cost->num_residuals()));
        if (!t.cost->Evaluate(t.blocks.data(), r.data(), nullptr)) continue;
        terms.push_back(std::move(t));
      }
    }
    for (const Term& t : terms)
      for (double* b : t.blocks) list(b);
    std::vector<MarginalizationTerm> marginalization_terms;
    for (const Term& t : terms) marginalization_terms.push_back({t.cost.get(), t.loss, t.blocks});
    if (prior_) {
      marginalization_terms.push_back({prior_.get(), prior_loss_.get(), prior_kept_});
      for (double* b : prior_kept_) list(b);
    }
    bool keeps = false;
    for (const auto& b : blocks) keeps |= !b.drop;
    if (keeps && !marginalization_terms.empty()) {
      set_prior(marginalize(marginalization_terms, blocks), oldest->t);
    } else {
      prior_.reset();
      prior_kept_.clear();
    }
    ++statistics_.marginalizations;
  }
  // Re-anchor the landmarks of the oldest keyframe in the next one that sees them.
  const Pose T_imu_left = rig_.T_left_imu.inverse();
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    std::optional<Eigen::Vector3d> p_IR;
    if (l.anchor == oldest->id && l.initialized) p_IR = landmark_in_world(l);
    l.observations.erase(oldest->id);
    if (l.anchor == oldest->id) {
      const auto next = std::find_if(l.observations.begin(), l.observations.end(),
                                     [](const auto& o) { return o.second.left.has_value(); });
      if (next == l.observations.end()) {
        it = landmarks_.erase(it);
        continue;
      }
      l.anchor = next->first;
      l.bearing = *next->second.left;
      l.initialized = false;
      if (p_IR) {
        const Pose T_IR_left = frame(l.anchor)->T_IR_imu() * T_imu_left;
        const Eigen::Vector3d p_left = T_IR_left.inverse() * *p_IR;
        if (p_left.z() > settings_.triangulation.min_depth_m) {
          l.inverse_depth = 1.0 / p_left.z();
          l.initialized = true;
        }
      }
    }
    if (l.observations.empty()) {
      it = landmarks_.erase(it);
      continue;
    }
    ++it;
  }
  frames_.pop_front();
  frames_.front()->preintegration.reset();
}

}  // namespace fmc
