#include "factors/bundle_tag_factor.hpp"

#include "core/error.hpp"

namespace fmc {

std::vector<double> bundle_tag_measurement(const Eigen::Vector2d& observed,
                                           const Eigen::Vector3d& p_world, const Pose& T_cam_body,
                                           const CameraCalibration& camera) {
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
          camera.intrinsics[0],
          camera.intrinsics[1],
          camera.intrinsics[2],
          camera.intrinsics[3],
          static_cast<double>(camera.distortion),
          camera.distortion_coeffs[0],
          camera.distortion_coeffs[1],
          camera.distortion_coeffs[2],
          camera.distortion_coeffs[3]};
}

std::unique_ptr<ceres::CostFunction> BundleTagFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  const auto& m = record.measurement;
  const int model = static_cast<int>(m[16]);
  if (model < 0 || model > 2 || m[16] != model)
    throw Error("bundle_tag: distortion model " + std::to_string(m[16]) +
                " is not 0 (none), 1 (radtan) or 2 (equidistant)");
  CameraCalibration camera;
  camera.intrinsics = Eigen::Vector4d(m[12], m[13], m[14], m[15]);
  camera.distortion = static_cast<DistortionModel>(model);
  camera.distortion_coeffs = Eigen::Vector4d(m[17], m[18], m[19], m[20]);
  const Pose T_cam_body(Eigen::Vector3d(m[5], m[6], m[7]),
                        Eigen::Quaterniond(m[11], m[8], m[9], m[10]));
  return std::unique_ptr<ceres::CostFunction>(
      BundleTagCornerResidual::create(BundleTagCornerResidual(
          {m[0], m[1]}, {m[2], m[3], m[4]}, T_cam_body, camera, whitening_matrix<2>(record))));
}

}  // namespace fmc
