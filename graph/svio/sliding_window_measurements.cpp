// Other sensors' readings in the window (svio.window.factors entries with a
// source): held until a keyframe near their stamp takes them, then factors on
// that keyframe's states, built by their registered type.
#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "graph/solver/factor_group_spec.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/svio/sliding_window_internals.hpp"

namespace fmc {

void SlidingWindowEstimator::add_measurement(const std::string& source, TimeNs t,
                                             const std::vector<double>& values) {
  bool taken = false;
  for (std::size_t i = 0; i < settings_.measurement_factors.size(); ++i) {
    const WindowMeasurementFactorSettings& m = settings_.measurement_factors[i];
    if (m.source != source) continue;
    const int size = measurement_types_[i]->measurement_size();
    if (static_cast<int>(values.size()) != size)
      throw Error("measurement '" + source + "' at " + format_seconds(t) + " s: has " +
                  std::to_string(values.size()) + " values, factor '" + m.type + "' takes " +
                  std::to_string(size));
    taken = true;
  }
  if (!taken) {
    ++statistics_.measurements_unused;
    return;
  }
  for (const double v : values)
    if (!std::isfinite(v))
      throw Error("measurement '" + source + "' at " + format_seconds(t) + " s: non-finite value");
  // Sources arrive in stamp order; one that does not is put in its place.
  auto at = pending_measurements_.end();
  while (at != pending_measurements_.begin() && std::prev(at)->t > t) --at;
  pending_measurements_.insert(at, {source, t, values});
}

void SlidingWindowEstimator::attach_measurements(Frame* frame) {
  // The keyframes' odometer (the tag gate's drift allowance).
  if (frame->t > last_path_t_) {
    const Eigen::Vector3d p = frame->T_IR_imu().p;
    if (last_path_point_) path_m_ += (p - *last_path_point_).norm();
    last_path_point_ = p;
    last_path_t_ = frame->t;
  }
  if (pending_measurements_.empty()) return;
  double longest_s = 0.0;
  // A reading ties one keyframe: the factors of its source on this keyframe
  // share it, and no later keyframe takes it again. The keyframe takes every
  // reading of the source at the stamp nearest its own (a frame's tag
  // corners are readings of one stamp).
  std::vector<std::pair<std::string, TimeNs>> taken;
  for (std::size_t i = 0; i < settings_.measurement_factors.size(); ++i) {
    const WindowMeasurementFactorSettings& m = settings_.measurement_factors[i];
    longest_s = std::max(longest_s, m.max_time_difference_s);
    const bool has = std::any_of(frame->measurements.begin(), frame->measurements.end(),
                                 [&](const Frame::Measurement& a) { return a.factor == i; });
    const bool dropped = std::find(frame->dropped_factors.begin(), frame->dropped_factors.end(),
                                   i) != frame->dropped_factors.end();
    if (has || dropped) continue;
    const TimeNs tolerance = seconds_to_ns(m.max_time_difference_s);
    auto nearest = pending_measurements_.end();
    for (auto it = pending_measurements_.begin(); it != pending_measurements_.end(); ++it) {
      if (it->source != m.source) continue;
      const TimeNs d = std::abs(it->t - frame->t);
      if (d <= tolerance &&
          (nearest == pending_measurements_.end() || d < std::abs(nearest->t - frame->t)))
        nearest = it;
    }
    if (nearest == pending_measurements_.end()) continue;
    const std::pair<std::string, TimeNs> reading{nearest->source, nearest->t};
    const std::size_t first = frame->measurements.size();
    for (const PendingMeasurement& p : pending_measurements_) {
      if (p.source != reading.first || p.t != reading.second) continue;
      frame->measurements.push_back({i, p.t, p.values});
      ++statistics_.measurements_attached;
    }
    const std::vector<StateKind> kinds = measurement_types_[i]->state_kinds();
    if (std::find(kinds.begin(), kinds.end(), StateKind::kWorldAnchor) != kinds.end())
      gate_tag_corners(frame, i, first);
    if (std::find(taken.begin(), taken.end(), reading) == taken.end()) taken.push_back(reading);
  }
  pending_measurements_.erase(
      std::remove_if(pending_measurements_.begin(), pending_measurements_.end(),
                     [&](const PendingMeasurement& p) {
                       return std::find(taken.begin(), taken.end(),
                                        std::pair<std::string, TimeNs>{p.source, p.t}) !=
                              taken.end();
                     }),
      pending_measurements_.end());
  // What no later keyframe can come near any more is spent.
  const TimeNs oldest_useful = frame->t - seconds_to_ns(longest_s);
  while (!pending_measurements_.empty() && pending_measurements_.front().t < oldest_useful) {
    pending_measurements_.pop_front();
    ++statistics_.measurements_unused;
  }
}

bool SlidingWindowEstimator::poses_measured() const {
  // A factor that also ties a window state measures the pose against that
  // state (a height against the barometer's zero), not the gauge directions.
  for (const auto& type : measurement_types_) {
    const std::vector<StateKind> kinds = type->state_kinds();
    if (kinds == std::vector<StateKind>{StateKind::kPose} ||
        kinds == std::vector<StateKind>{StateKind::kPose, StateKind::kSpeedBias})
      return true;
  }
  return false;
}

double* SlidingWindowEstimator::window_state_block(const StateKind& kind) {
  auto it = window_states_.find(kind.name);
  if (it == window_states_.end()) {
    it = window_states_
             .emplace(kind.name,
                      WindowState{kind, std::vector<double>(
                                            static_cast<std::size_t>(kind.parameter_size), 0.0)})
             .first;
  }
  return it->second.values.data();
}

void SlidingWindowEstimator::set_window_state(const StateKind& kind,
                                              const std::vector<double>& values) {
  if (!is_shared_state_kind(kind) || static_cast<int>(values.size()) != kind.parameter_size)
    throw Error(std::string("window state '") + kind.name + "': " +
                (is_shared_state_kind(kind) ? "takes " + std::to_string(kind.parameter_size) +
                                                  " values, got " + std::to_string(values.size())
                                            : "not a state the window shares"));
  for (const double v : values)
    if (!std::isfinite(v)) throw Error(std::string("window state '") + kind.name + "': not finite");
  std::copy(values.begin(), values.end(), window_state_block(kind));
}

const std::vector<double>* SlidingWindowEstimator::window_state(const std::string& kind) const {
  const auto it = window_states_.find(kind);
  return it == window_states_.end() ? nullptr : &it->second.values;
}

SlidingWindowEstimator::Term SlidingWindowEstimator::measurement_term(Frame* frame,
                                                                      std::size_t index) {
  const Frame::Measurement& a = frame->measurements[index];
  const WindowMeasurementFactorSettings& m = settings_.measurement_factors[a.factor];
  const FactorType& type = *measurement_types_[a.factor];
  FactorRecord record;
  record.type = m.type;
  record.source = m.source;
  record.group = m.group;
  record.stamp = a.t;
  record.measurement = a.values;
  record.sqrt_information = diagonal_sqrt_information(m.sigma);
  Term term;
  for (const StateKind kind : type.state_kinds()) {
    record.keys.push_back(record.keys.size());
    term.blocks.push_back(kind == StateKind::kPose        ? frame->pose.data()
                          : kind == StateKind::kSpeedBias ? frame->speed_bias.data()
                                                          : window_state_block(kind));
  }
  term.cost = type.create_cost(record);
  term.loss = measurement_losses_[a.factor].get();
  return term;
}

std::vector<SlidingWindowEstimator::Term> SlidingWindowEstimator::measurement_terms(Frame* frame) {
  std::vector<Term> terms;
  for (std::size_t i = 0; i < frame->measurements.size(); ++i)
    terms.push_back(measurement_term(frame, i));
  return terms;
}

}  // namespace fmc
