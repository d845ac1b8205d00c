#include "graph/tags/joint_tag_estimator.hpp"

#include <ceres/ceres.h>

#include <array>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "factors/bundle_tag_factor.hpp"
#include "graph/solver/factor_group_spec.hpp"
#include "graph/solver/problem_builder.hpp"

namespace fmc {
namespace {

struct Solution {
  Pose pose;
  double cost = 0.0;
  bool usable = false;
};

class JointProblem {
 public:
  JointProblem(const std::vector<TagObservation>& observations, const TagMap& map,
               const CameraChain& cameras, const JointTagSettings& settings)
      : settings_(settings) {
    loss_ = std::make_unique<ceres::HuberLoss>(settings.huber_px / settings.corner_sigma_px);
    const double whitening = 1.0 / settings.corner_sigma_px;
    for (const BundleTagMeasurement& corner : tag_corner_measurements(observations, map, cameras)) {
      FactorRecord record;
      record.type = "bundle_tag";
      record.source = "atm";
      record.group = "tag_corners";
      record.keys = {0};
      record.measurement = corner.encode();
      record.sqrt_information = {whitening, 0.0, 0.0, whitening};
      records_.push_back(std::move(record));
    }
  }

  int corners() const { return static_cast<int>(records_.size()); }

  // Solves from `start` in `block` (7 values); `kept` takes the problem
  // (which points into `block`) for the covariance.
  Solution solve(const Pose& start, double* block, std::unique_ptr<ProblemBuilder>* kept) {
    double* const x = block;
    pose_to_parameters(start, x);
    auto problem = std::make_unique<ProblemBuilder>();
    problem->add_state(x, StateKind::kPose);
    for (const FactorRecord& r : records_)
      problem->add_factor(*settings_.corner_factor, r, {x}, loss_.get());
    ceres::Solver::Options solver;
    solver.max_num_iterations = settings_.max_iterations;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem->problem(), &summary);
    Solution s;
    s.pose = pose_from_parameters(x);
    s.cost = summary.final_cost;
    s.usable = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
    if (kept != nullptr) *kept = std::move(problem);
    return s;
  }

 private:
  JointTagSettings settings_;
  std::unique_ptr<ceres::LossFunction> loss_;
  std::vector<FactorRecord> records_;  // one per corner
};

}  // namespace

bool fits_corner_factor(const FactorType& type) {
  return type.state_kinds() == std::vector<StateKind>{StateKind::kPose} &&
         type.measurement_size() == BundleTagMeasurement::kSize && type.residual_size() == 2;
}

std::shared_ptr<const FactorType> corner_factor_type(const Registries& registries,
                                                     const ConfigNode& node) {
  return registered_factor_type(registries, node, fits_corner_factor, "a tag corner's factor",
                                "it must tie one pose, take the 21-value bundle_tag measurement "
                                "and give a pixel residual (2)");
}

std::vector<BundleTagMeasurement> tag_corner_measurements(
    const std::vector<TagObservation>& observations, const TagMap& map,
    const CameraChain& cameras) {
  std::vector<BundleTagMeasurement> corners;
  corners.reserve(4 * observations.size());
  for (const auto& o : observations) {
    const TagBundle& bundle = map.bundles[o.bundle];
    const TagInBundle& tag = bundle.tags[o.tag];
    const CameraCalibration& camera = cameras.cameras[static_cast<std::size_t>(o.camera)];
    for (std::size_t k = 0; k < 4; ++k) {
      const Eigen::Vector3d p_world =
          bundle.T_world_bundle * (tag.T_bundle_tag * tag_corner(tag.size_m, k));
      corners.push_back(
          BundleTagMeasurement::of(o.detection.corners[k], p_world, camera.T_cam_imu, camera));
    }
  }
  return corners;
}

JointTagEstimate estimate_joint_tag_pose(const std::vector<TagObservation>& observations,
                                         const TagMap& map, const CameraChain& cameras,
                                         const Pose& initial, const std::vector<Pose>& alternatives,
                                         const JointTagSettings& settings) {
  JointTagEstimate out;
  JointProblem joint(observations, map, cameras, settings);
  out.corners = joint.corners();
  if (out.corners < 4) return out;
  // Every start is solved; the least cost wins. Two solutions are the same
  // minimum within 1 cm and 0.5 degrees (planar ambiguities are metres and
  // degrees apart; a looser test keeps two runs into one minimum from
  // looking ambiguous).
  // Each start's problem is kept: the winner's gives the covariance.
  struct Run {
    Solution solution;
    std::array<double, kPoseParameterSize> block{};
    std::unique_ptr<ProblemBuilder> problem;
  };
  std::vector<std::unique_ptr<Run>> runs;  // stable blocks: each problem points into its own
  for (std::size_t k = 0; k <= alternatives.size(); ++k) {
    auto run = std::make_unique<Run>();
    run->solution =
        joint.solve(k == 0 ? initial : alternatives[k - 1], run->block.data(), &run->problem);
    runs.push_back(std::move(run));
  }
  const Run* best = nullptr;
  for (const auto& r : runs) {
    if (r->solution.usable && (best == nullptr || r->solution.cost < best->solution.cost))
      best = r.get();
  }
  if (best == nullptr) return out;
  const auto same = [](const Pose& a, const Pose& b) {
    const Vector6d d = boxminus(a, b);
    return d.head<3>().norm() < 0.01 && d.tail<3>().norm() < 0.5 * M_PI / 180.0;
  };
  const Solution& solution = best->solution;
  out.ambiguity_ratio = std::numeric_limits<double>::infinity();
  for (const auto& r : runs) {
    if (r->solution.usable && !same(r->solution.pose, solution.pose))
      out.ambiguity_ratio =
          std::min(out.ambiguity_ratio, r->solution.cost / std::max(solution.cost, 1e-12));
  }
  ceres::Problem* const problem = &best->problem->problem();
  const double* const block = best->block.data();
  out.T_world_body = solution.pose;
  out.cost = solution.cost;
  out.converged = true;
  // cost = 1/2 sum |r / sigma|^2 (inside the Huber region): RMS in pixels.
  out.rms_px = settings.corner_sigma_px * std::sqrt(2.0 * solution.cost / out.corners);
  // Covariance of the tangent at the solution: (J^T J)^-1 of the whitened
  // residuals, already in m^2 and rad^2 since residuals are in sigmas.
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.null_space_rank = -1;
  ceres::Covariance covariance(options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{block, block}};
  if (covariance.Compute(blocks, problem)) {
    double c[36];
    if (covariance.GetCovarianceMatrixInTangentSpace({block}, c)) {
      out.covariance = rotation_vector_covariance(
          Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c));
      out.has_covariance = out.covariance.allFinite();
    }
  }
  return out;
}

}  // namespace fmc
