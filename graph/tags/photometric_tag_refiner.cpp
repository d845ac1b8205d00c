#include "graph/tags/photometric_tag_refiner.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <optional>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "factors/tag_photometric_factor.hpp"
#include "frontends/tag36h11_pattern.hpp"
#include "graph/solver/factor_group_spec.hpp"
#include "graph/solver/problem_builder.hpp"
#include "graph/solver/tangent_jacobian.hpp"

namespace fmc {

bool fits_photometric_factor(const FactorType& type) {
  return type.state_kinds() == std::vector<StateKind>{StateKind::kPose, StateKind::kTagResponse} &&
         type.measurement_size() == FactorType::kVariableSize;
}

std::shared_ptr<const FactorType> photometric_factor_type(const Registries& registries,
                                                          const ConfigNode& node) {
  return registered_factor_type(registries, node, fits_photometric_factor,
                                "the photometric refinement's factor",
                                "it must tie a pose and a tag_response and take the "
                                "tag_photometric_patch measurement");
}

namespace {

// Where the ray through normalized point n (camera frame) meets the tag plane
// z = 0, in tag coordinates; nullopt when it does not (behind the camera).
std::optional<Eigen::Vector2d> on_tag(const Pose& T_tag_cam, const Eigen::Vector2d& n) {
  const Eigen::Vector3d d = T_tag_cam.q * Eigen::Vector3d(n.x(), n.y(), 1.0);
  const Eigen::Vector3d& o = T_tag_cam.p;
  if (!(d.z() * o.z() < 0.0)) return std::nullopt;
  const double s = -o.z() / d.z();
  return Eigen::Vector2d(o.x() + s * d.x(), o.y() + s * d.y());
}

// The first block's (the pose's) covariance in its tangent, (J^T J)^-1 of the
// robustified tangent Jacobian at the solution over all `blocks`; nullopt when
// J^T J is rank-deficient. With a few dozen unknowns and thousands of rows
// this is cheaper than ceres::Covariance's dense SVD of J.
std::optional<Matrix6d> pose_tangent_covariance(ceres::Problem& problem,
                                                const std::vector<double*>& blocks) {
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = blocks;
  evaluate.apply_loss_function = true;
  const std::optional<RowMajorSparse> J = tangent_jacobian(problem, evaluate);
  if (!J) return std::nullopt;
  const Eigen::MatrixXd H = Eigen::MatrixXd(Eigen::SparseMatrix<double>(J->transpose() * *J));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(H);
  if (eigen.info() != Eigen::Success) return std::nullopt;
  const Eigen::VectorXd& lambda = eigen.eigenvalues();  // ascending
  if (!(lambda[0] > 1e-12 * lambda[lambda.size() - 1])) return std::nullopt;
  const Eigen::MatrixXd& V = eigen.eigenvectors();
  const Eigen::MatrixXd V_pose = V.topRows<6>();
  return Matrix6d(V_pose * lambda.cwiseInverse().asDiagonal() * V_pose.transpose());
}

}  // namespace

struct PhotometricTagRefiner::TagSamples {
  std::size_t observation = 0;
  std::vector<TagPixelSample> pixels;
  double black_dn = 0.0, contrast_dn = 0.0;  // the affine response's start
};

PhotometricTagRefiner::PhotometricTagRefiner(const TagMap& map, const CameraChain& cameras,
                                             PhotometricTagSettings settings)
    : map_(map), cameras_(cameras), settings_(settings) {
  for (const auto& c : cameras_.cameras) {
    models_.emplace_back(c);
    const CameraModel& model = models_.back();
    std::vector<Eigen::Vector2d>& rays = pixel_rays_.emplace_back();
    rays.reserve(static_cast<std::size_t>(std::max(0, c.width * c.height)));
    for (int v = 0; v < c.height; ++v)
      for (int u = 0; u < c.width; ++u) rays.push_back(model.undistort(model.from_pixel({u, v})));
  }
  if (map_.family != "tag36h11")
    throw Error("photometric tag refinement: the pattern of family '" + map_.family +
                "' is not known (tag36h11 only)");
  for (const auto& b : map_.bundles) {
    patterns_.emplace_back();
    for (const auto& t : b.tags)
      patterns_.back().push_back(std::make_shared<const TagPattern>(tag36h11_pattern(t.id)));
  }
}

// The pixels of observation i (in `image`, seen from T_world_body_start)
// that inform the refinement, with the tag's affine response at the start;
// nullopt when the tag gives too few or too flat pixels.
std::optional<PhotometricTagRefiner::TagSamples> PhotometricTagRefiner::sample_tag(
    const std::vector<TagObservation>& observations, std::size_t i, const cv::Mat* image,
    const Pose& T_world_body_start) const {
  const TagObservation& o = observations[i];
  const CameraCalibration& camera = cameras_.cameras[static_cast<std::size_t>(o.camera)];
  const CameraModel& model = models_[static_cast<std::size_t>(o.camera)];
  const TagInBundle& tag = map_.bundles[o.bundle].tags[o.tag];
  const TagPattern& pattern = *patterns_[o.bundle][o.tag];
  const Pose T_world_tag = map_.bundles[o.bundle].T_world_bundle * tag.T_bundle_tag;
  const Pose T_cam_tag = camera.T_cam_imu * T_world_body_start.inverse() * T_world_tag;
  const Pose T_tag_cam = T_cam_tag.inverse();
  const double cell = tag.size_m / (pattern.cells - 2);
  const double half = 0.5 * pattern.cells * cell;
  // The pixels that see the tag's grid (its white border included).
  double u0 = image->cols, v0 = image->rows, u1 = -1.0, v1 = -1.0;
  bool projects = true;
  for (const auto& [x, y] : {std::pair{-half, -half}, std::pair{half, -half}, std::pair{half, half},
                             std::pair{-half, half}}) {
    const auto px = model.project(T_cam_tag * Eigen::Vector3d(x, y, 0.0));
    if (!px) {
      projects = false;
      break;
    }
    u0 = std::min(u0, px->x());
    v0 = std::min(v0, px->y());
    u1 = std::max(u1, px->x());
    v1 = std::max(v1, px->y());
  }
  if (!projects) return std::nullopt;
  const int ua = std::max(0, static_cast<int>(std::ceil(u0)));
  const int va = std::max(0, static_cast<int>(std::ceil(v0)));
  const int ub = std::min(image->cols - 1, static_cast<int>(std::floor(u1)));
  const int vb = std::min(image->rows - 1, static_cast<int>(std::floor(v1)));
  if (ub < ua || vb < va) return std::nullopt;
  const double area = static_cast<double>(ub - ua + 1) * (vb - va + 1);
  // A regular grid of at most max_pixels_per_tag pixels over the box (a
  // fractional step: a box just over the budget loses few pixels).
  const double step = std::max(1.0, std::sqrt(area / std::max(1, settings_.max_pixels_per_tag)));
  // The pixel footprint on the tag, from the pixel nearest the tag's centre
  // (it varies by a few per cent across a tag: a symmetric blur error).
  const auto n_at = [&](double u, double v) { return model.undistort(model.from_pixel({u, v})); };
  const std::vector<Eigen::Vector2d>& rays = pixel_rays_[static_cast<std::size_t>(o.camera)];
  const bool calibrated_size = image->cols == camera.width && image->rows == camera.height;
  const auto pixel_ray = [&](int u, int v) {
    return calibrated_size ? rays[static_cast<std::size_t>(v * camera.width + u)] : n_at(u, v);
  };
  const double uc = std::round(0.5 * (u0 + u1)), vc = std::round(0.5 * (v0 + v1));
  const auto l = on_tag(T_tag_cam, n_at(uc - 0.5, vc)), r = on_tag(T_tag_cam, n_at(uc + 0.5, vc));
  const auto t = on_tag(T_tag_cam, n_at(uc, vc - 0.5)), b = on_tag(T_tag_cam, n_at(uc, vc + 0.5));
  if (!l || !r || !t || !b) return std::nullopt;
  const Eigen::Vector2d eu = *r - *l, ev = *b - *t;
  const double hx = 0.5 * (std::abs(eu.x()) + std::abs(ev.x()));
  const double hy = 0.5 * (std::abs(eu.y()) + std::abs(ev.y()));
  // Footprints must stay on the grid while the pose moves by a fraction of a cell.
  const double limit = half - 0.25 * cell;
  const double reach = cell / 3.0;
  int flat = 0;
  TagSamples ts;
  ts.observation = i;
  double sw = 0.0, sww = 0.0, si = 0.0, swi = 0.0;
  for (double fv = va; fv <= vb + 0.5; fv += step) {
    const int v = static_cast<int>(std::lround(fv));
    if (v > vb) break;
    for (double fu = ua; fu <= ub + 0.5; fu += step) {
      const int u = static_cast<int>(std::lround(fu));
      if (u > ub) break;
      const double dn = image->at<unsigned char>(v, u);
      if (dn < 2.0 || dn > 253.0) continue;  // clipped: the affine model does not hold
      const Eigen::Vector2d n = pixel_ray(u, v);
      const auto c = on_tag(T_tag_cam, n);
      if (!c) continue;
      TagPixelSample s;
      s.intensity_dn = dn;
      s.ray_cam = Eigen::Vector3d(n.x(), n.y(), 1.0);
      s.half_footprint_x_m = hx;
      s.half_footprint_y_m = hy;
      if (std::abs(c->x()) + s.half_footprint_x_m > limit ||
          std::abs(c->y()) + s.half_footprint_y_m > limit)
        continue;
      const double w = pattern.box_filtered(c->x(), c->y(), s.half_footprint_x_m,
                                            s.half_footprint_y_m, tag.size_m);
      // Only pixels near a cell edge inform the pose; of the flat ones
      // (a third of a cell from any edge) every fourth is kept for the
      // response (black level and contrast).
      const double grown = pattern.box_filtered(c->x(), c->y(), s.half_footprint_x_m + reach,
                                                s.half_footprint_y_m + reach, tag.size_m);
      if ((grown < 1e-9 || grown > 1.0 - 1e-9) && (++flat % 4) != 0) continue;
      sw += w;
      sww += w * w;
      si += dn;
      swi += w * dn;
      ts.pixels.push_back(s);
    }
  }
  // The affine response at the start: least squares of dn on w.
  const double m = static_cast<double>(ts.pixels.size());
  const double det = m * sww - sw * sw;
  if (m < 16.0 || !(det > 1e-9 * m * m)) return std::nullopt;
  ts.contrast_dn = (m * swi - sw * si) / det;
  ts.black_dn = (si - ts.contrast_dn * sw) / m;
  if (!(ts.contrast_dn > 5.0)) return std::nullopt;  // no usable contrast on this tag
  return ts;
}

PhotometricTagEstimate PhotometricTagRefiner::refine(
    const std::vector<TagObservation>& observations, const std::array<const cv::Mat*, 2>& images,
    const Pose& T_world_body_start, const Matrix6d* start_covariance) const {
  PhotometricTagEstimate out;
  std::vector<TagSamples> samples;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const cv::Mat* image = images[static_cast<std::size_t>(observations[i].camera)];
    if (image == nullptr || image->empty() || image->type() != CV_8UC1) continue;
    if (auto ts = sample_tag(observations, i, image, T_world_body_start))
      samples.push_back(std::move(*ts));
  }
  if (samples.empty()) return out;

  double pose[kPoseParameterSize];
  pose_to_parameters(T_world_body_start, pose);
  std::vector<std::array<double, 2>> responses(samples.size());
  ProblemBuilder builder;
  ceres::Problem& problem = builder.problem();
  builder.add_state(pose, StateKind::kPose);
  std::vector<double*> blocks = {pose};  // the covariance's column order
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const TagObservation& o = observations[samples[k].observation];
    const TagBundle& bundle = map_.bundles[o.bundle];
    const TagInBundle& tag = bundle.tags[o.tag];
    responses[k] = {samples[k].black_dn, samples[k].contrast_dn};
    out.pixels += static_cast<int>(samples[k].pixels.size());
    // One record per tag and camera, the Huber loss per pixel inside it.
    TagPhotometricPatchMeasurement m;
    m.pattern = *patterns_[o.bundle][o.tag];
    m.tag_size_m = tag.size_m;
    m.T_world_tag = bundle.T_world_bundle * tag.T_bundle_tag;
    m.T_cam_body = cameras_.cameras[static_cast<std::size_t>(o.camera)].T_cam_imu;
    m.sigma_dn = settings_.sigma_dn;
    m.huber_threshold = settings_.huber_dn / settings_.sigma_dn;
    m.samples = std::move(samples[k].pixels);
    FactorRecord record;
    record.type = "tag_photometric_patch";
    record.source = "atm";
    record.group = "tag_pixels";
    record.keys = {0, 1};
    record.measurement = m.encode();
    record.sqrt_information = {1.0};
    builder.add_state(responses[k].data(), StateKind::kTagResponse);
    builder.add_factor(*settings_.pixel_factor, record, {pose, responses[k].data()}, nullptr);
    blocks.push_back(responses[k].data());
  }
  out.tags = static_cast<int>(samples.size());
  ceres::Solver::Options solver;
  solver.max_num_iterations = settings_.max_iterations;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;  // 22 unknowns, thousands of rows
  solver.function_tolerance = 1e-4;  // relative cost change: the pose has stopped moving
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable() || !std::isfinite(summary.final_cost)) return out;
  out.T_world_body = pose_from_parameters(pose);
  const Vector6d moved = boxminus(out.T_world_body, T_world_body_start);
  double max_move_m = settings_.max_correction_m, max_move_rad = settings_.max_correction_rad;
  if (start_covariance != nullptr && start_covariance->allFinite()) {
    const double k = settings_.max_correction_sigmas;
    max_move_m =
        std::max(max_move_m, k * std::sqrt(start_covariance->topLeftCorner<3, 3>().trace()));
    max_move_rad =
        std::max(max_move_rad, k * std::sqrt(start_covariance->bottomRightCorner<3, 3>().trace()));
  }
  if (moved.head<3>().norm() > max_move_m || moved.tail<3>().norm() > max_move_rad) return out;
  out.converged = true;
  out.rms_dn = settings_.sigma_dn * std::sqrt(2.0 * summary.final_cost / out.pixels);
  // Covariance of the pose tangent: (J^T J)^-1 in sigma units, times the
  // a-posteriori variance factor (the fit's residual variance over sigma^2).
  const int parameters = 6 + 2 * out.tags;
  if (out.pixels > parameters) {
    const auto tangent = pose_tangent_covariance(problem, blocks);
    if (tangent) {
      const double variance_factor = 2.0 * summary.final_cost / (out.pixels - parameters);
      out.covariance = variance_factor * rotation_vector_covariance(*tangent);
      out.has_covariance = out.covariance.allFinite();
    }
  }
  return out;
}

}  // namespace fmc
