// tag_photometric: the brightness of one pixel on a tag against the world pose
// of the camera body, for the photometric refinement of Case 4 (beyond the
// paper). The pixel's ray (undistorted, so the distortion model is exact) is
// intersected with the tag's plane; the pattern, box-filtered over the pixel's
// footprint on the tag, predicts the brightness through an affine response
//   residual = (I - (a + b * W(x, y))) / sigma_dn,
// with W the white fraction of the footprint (TagPattern::box_filtered) and
// (a, b) the black level and contrast of this tag in this camera (unknowns:
// shading differs per tag and camera). Every pixel of every tag edge informs
// the pose, where the corners give four points per tag and are biased on small
// tags by the neighbouring cells' edges.
// Parameters: the body pose [p_world_body, q_world_body (x,y,z,w)] (7) and
// [a, b] (2). Analytic Jacobians (a refinement solves thousands of these).
#pragma once

#include <ceres/cost_function.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "core/pose.hpp"
#include "core/tag_pattern.hpp"
#include "factors/factor_type.hpp"

namespace fmc {

struct TagPixelSample {
  double intensity_dn = 0.0;
  Eigen::Vector3d ray_cam;                                    // (x, y, 1), undistorted normalized
  double half_footprint_x_m = 0.0, half_footprint_y_m = 0.0;  // on the tag, at the start pose
};

class TagPhotometricCost final : public ceres::SizedCostFunction<1, 7, 2> {
 public:
  TagPhotometricCost(const TagPixelSample& sample, std::shared_ptr<const TagPattern> pattern,
                     double tag_size_m, const Pose& T_world_tag, const Pose& T_cam_body,
                     double sigma_dn);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  TagPixelSample sample_;
  std::shared_ptr<const TagPattern> pattern_;
  double tag_size_m_;
  Pose T_tag_world_, T_body_cam_;
  double sigma_dn_;
};

// tag_photometric_patch: the pixels of one tag in one camera as one residual
// block of the same residuals (the refinement's form). The tag's and camera's
// part of the geometry is computed once per evaluation, not once per pixel,
// and Ceres handles one block per tag instead of hundreds. Ceres applies a
// loss to a block's whole squared norm, so the per-pixel Huber loss is applied
// here: each residual r becomes sign(r) sqrt(rho(r^2)), whose squares sum to
// the robust cost, with its Jacobian row scaled by d/dr of that
// (huber_threshold <= 0: plain least squares).
class TagPhotometricPatchCost final : public ceres::CostFunction {
 public:
  TagPhotometricPatchCost(std::vector<TagPixelSample> samples,
                          std::shared_ptr<const TagPattern> pattern, double tag_size_m,
                          const Pose& T_world_tag, const Pose& T_cam_body, double sigma_dn,
                          double huber_threshold);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::vector<TagPixelSample> samples_;
  std::shared_ptr<const TagPattern> pattern_;
  double tag_size_m_;
  Pose T_tag_world_, T_body_cam_;
  double sigma_dn_, huber_threshold_;
};

// The measurement of a tag_photometric_patch record: the tag (pattern, size,
// world pose), the camera (T_cam_body), the noise and Huber threshold (in
// sigmas), and the pixels. Layout: [cells, white (cells^2), size_m,
// T_world_tag (p, q_xyzw), T_cam_body (p, q_xyzw), sigma_dn, huber, then per
// pixel intensity, ray (3), half footprint x, y]. Poses are copied as they are
// (not renormalised), so a record rebuilds its cost bit for bit.
struct TagPhotometricPatchMeasurement {
  TagPattern pattern;
  double tag_size_m = 0.0;
  Pose T_world_tag, T_cam_body;
  double sigma_dn = 1.0, huber_threshold = 0.0;
  std::vector<TagPixelSample> samples;

  std::vector<double> encode() const;
  // Throws fmc::Error on values that are no such measurement.
  static TagPhotometricPatchMeasurement decode(const std::vector<double>& values);
};

// The registered tag_photometric_patch: ties a body pose and the tag's
// response [a, b] in that camera (StateKind::kTagResponse); one residual per
// pixel; the record's scalar sqrt-information divides sigma_dn.
class TagPhotometricPatchFactor final : public FactorType {
 public:
  std::vector<StateKind> state_kinds() const override {
    return {StateKind::kPose, StateKind::kTagResponse};
  }
  int measurement_size() const override { return kVariableSize; }
  int residual_size() const override { return kVariableSize; }
  std::unique_ptr<ceres::CostFunction> create_cost(const FactorRecord& record) const override;
};

}  // namespace fmc
