// The sliding window's own state (frames, landmarks, the Ceres problem of a
// solve) and what its source files share; not part of the interface.
#pragma once

#include <ceres/ceres.h>

#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "core/pose_manifold.hpp"
#include "graph/solver/problem_builder.hpp"
#include "graph/svio/sliding_window_estimator.hpp"

namespace fmc {

struct SlidingWindowEstimator::Frame {
  long id = 0;
  TimeNs t = 0;
  std::array<double, 7> pose{};
  std::array<double, 9> speed_bias{};
  std::optional<ImuPreintegrator> preintegration;  // from the previous frame of the window
  // Source measurements tied to this keyframe (settings.measurement_factors).
  struct Measurement {
    std::size_t factor = 0;  // index into settings.measurement_factors
    TimeNs t = 0;
    std::vector<double> values;
  };
  std::vector<Measurement> measurements;
  // Measurement factors whose readings the tag gate dropped here: this
  // keyframe takes no later ones of them.
  std::vector<std::size_t> dropped_factors;

  NavigationState state() const {
    NavigationState s;
    s.t = t;
    s.T_IR_imu = pose_from_parameters(pose.data());
    s.v_IR = Eigen::Map<const Eigen::Vector3d>(speed_bias.data());
    s.accel_bias = Eigen::Map<const Eigen::Vector3d>(speed_bias.data() + 3);
    s.gyro_bias = Eigen::Map<const Eigen::Vector3d>(speed_bias.data() + 6);
    return s;
  }
  void set(const NavigationState& s) {
    t = s.t;
    pose_to_parameters(s.T_IR_imu, pose.data());
    Eigen::Map<Eigen::Vector3d>(speed_bias.data()) = s.v_IR;
    Eigen::Map<Eigen::Vector3d>(speed_bias.data() + 3) = s.accel_bias;
    Eigen::Map<Eigen::Vector3d>(speed_bias.data() + 6) = s.gyro_bias;
  }
  Pose T_IR_imu() const { return pose_from_parameters(pose.data()); }
};

struct SlidingWindowEstimator::Landmark {
  struct Observation {
    std::optional<Eigen::Vector2d> left, right;  // undistorted normalized
    // Unitless sqrt-information shapes (TrackedFeature::*_noise_shape).
    Eigen::Matrix2d left_shape = Eigen::Matrix2d::Identity();
    Eigen::Matrix2d right_shape = Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d& shape(bool in_right) const {
      return in_right ? right_shape : left_shape;
    }
  };
  long anchor = 0;  // frame id
  Eigen::Vector2d bearing = Eigen::Vector2d::Zero();
  double inverse_depth = 0.0;
  // Where a window solve holds the inverse depth while it runs (null: in
  // inverse_depth itself); see solve_window.
  double* depth_block = nullptr;
  double* depth() { return depth_block != nullptr ? depth_block : &inverse_depth; }
  bool initialized = false;
  int outliers = 0;                          // observations removed so far
  std::map<long, Observation> observations;  // frame id -> observation

  // Observations that tie the landmark to a frame other than its anchor.
  int other_frames() const {
    int n = 0;
    for (const auto& [id, o] : observations) n += id != anchor && (o.left || o.right);
    return n;
  }
};

// One Ceres problem over window states (graph/solver/problem_builder.hpp):
// the frames' states by kind; the inverse depths come in with their factors.
struct SlidingWindowEstimator::Problem {
  ProblemBuilder builder;
  ceres::Problem& problem = builder.problem();
  int landmarks = 0;

  void add_frame(Frame* f, bool pose_constant, bool speed_bias_constant) {
    if (builder.has_state(f->pose.data())) return;
    builder.add_state(f->pose.data(), StateKind::kPose, pose_constant);
    builder.add_state(f->speed_bias.data(), StateKind::kSpeedBias, speed_bias_constant);
  }
  void add(Term term) { builder.add_cost(std::move(term.cost), term.blocks, term.loss); }
};

namespace window_internal {

constexpr double kMinInverseDepth = 1e-3;  // 1 km

inline FactorRecord make_record(const WindowFactorSettings& family, TimeNs stamp,
                                std::vector<double> measurement,
                                std::vector<double> sqrt_information) {
  FactorRecord record;
  record.type = family.type;
  record.source = "svio";
  record.group = family.type;
  record.stamp = stamp;
  record.measurement = std::move(measurement);
  record.sqrt_information = std::move(sqrt_information);
  return record;
}

// Whether a term evaluates to finite residuals where the states are now. A
// reprojection whose point is behind the camera cannot; Ceres would fail the
// whole solve at its first evaluation.
inline bool evaluates_here(const ceres::CostFunction& cost, const std::vector<double*>& blocks) {
  std::vector<double> r(static_cast<std::size_t>(cost.num_residuals()));
  if (!cost.Evaluate(blocks.data(), r.data(), nullptr)) return false;
  for (const double v : r)
    if (!std::isfinite(v)) return false;
  return true;
}

inline bool finite_state(const NavigationState& s) {
  return s.T_IR_imu.p.allFinite() && s.T_IR_imu.q.coeffs().allFinite() && s.v_IR.allFinite() &&
         s.accel_bias.allFinite() && s.gyro_bias.allFinite();
}

}  // namespace window_internal
}  // namespace fmc
