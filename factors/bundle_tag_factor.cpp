#include "factors/bundle_tag_factor.hpp"

#include "core/error.hpp"

namespace fmc {

BundleTagMeasurement BundleTagMeasurement::of(const Eigen::Vector2d& observed,
                                              const Eigen::Vector3d& p_world,
                                              const Pose& T_cam_body,
                                              const CameraCalibration& camera) {
  BundleTagMeasurement m;
  m.observed = observed;
  m.p_world = p_world;
  m.T_cam_body = T_cam_body;
  m.intrinsics = camera.intrinsics;
  m.distortion = camera.distortion;
  m.distortion_coeffs = camera.distortion_coeffs;
  return m;
}

std::vector<double> BundleTagMeasurement::encode() const {
  const Eigen::Quaterniond& q = T_cam_body.q;
  return {observed.x(),
          observed.y(),
          p_world.x(),
          p_world.y(),
          p_world.z(),
          T_cam_body.p.x(),
          T_cam_body.p.y(),
          T_cam_body.p.z(),
          q.x(),
          q.y(),
          q.z(),
          q.w(),
          intrinsics[0],
          intrinsics[1],
          intrinsics[2],
          intrinsics[3],
          static_cast<double>(distortion),
          distortion_coeffs[0],
          distortion_coeffs[1],
          distortion_coeffs[2],
          distortion_coeffs[3]};
}

BundleTagMeasurement BundleTagMeasurement::decode(const std::vector<double>& m) {
  const int model = static_cast<int>(m[16]);
  if (model < 0 || model > 2 || m[16] != model)
    throw Error("bundle_tag: distortion model " + std::to_string(m[16]) +
                " is not 0 (none), 1 (radtan) or 2 (equidistant)");
  BundleTagMeasurement out;
  out.observed = Eigen::Vector2d(m[0], m[1]);
  out.p_world = Eigen::Vector3d(m[2], m[3], m[4]);
  out.T_cam_body =
      Pose(Eigen::Vector3d(m[5], m[6], m[7]), Eigen::Quaterniond(m[11], m[8], m[9], m[10]));
  out.intrinsics = Eigen::Vector4d(m[12], m[13], m[14], m[15]);
  out.distortion = static_cast<DistortionModel>(model);
  out.distortion_coeffs = Eigen::Vector4d(m[17], m[18], m[19], m[20]);
  return out;
}

std::unique_ptr<ceres::CostFunction> BundleTagFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  return std::unique_ptr<ceres::CostFunction>(
      BundleTagCornerResidual::create(BundleTagCornerResidual(
          BundleTagMeasurement::decode(record.measurement), whitening_matrix<2>(record))));
}

}  // namespace fmc
