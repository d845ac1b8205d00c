#include "factors/stereo_reprojection_factor.hpp"

namespace fmc {
namespace {

Pose pose_at(const std::vector<double>& m, std::size_t at) {
  return Pose(Eigen::Vector3d(m[at], m[at + 1], m[at + 2]),
              Eigen::Quaterniond(m[at + 6], m[at + 3], m[at + 4], m[at + 5]));
}

void append_pose(std::vector<double>* m, const Pose& T) {
  m->insert(m->end(), {T.p.x(), T.p.y(), T.p.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()});
}

}  // namespace

std::vector<double> stereo_reprojection_measurement(const Eigen::Vector2d& anchor_bearing,
                                                    const Eigen::Vector2d& observed,
                                                    const Pose& T_left_imu, const Pose& T_cam_imu) {
  std::vector<double> m = {anchor_bearing.x(), anchor_bearing.y(), observed.x(), observed.y()};
  append_pose(&m, T_left_imu);
  append_pose(&m, T_cam_imu);
  return m;
}

StereoReprojectionResidual::StereoReprojectionResidual(const std::vector<double>& m,
                                                       const Eigen::Matrix2d& whitening)
    : bearing_(m[0], m[1], 1.0),
      observed_(m[2], m[3]),
      T_imu_left_(pose_at(m, 4).inverse()),
      T_cam_imu_(pose_at(m, 11)),
      whitening_(whitening) {}

std::unique_ptr<ceres::CostFunction> StereoReprojectionFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  return std::make_unique<ceres::AutoDiffCostFunction<StereoReprojectionResidual, 2, 7, 7, 1>>(
      new StereoReprojectionResidual(record.measurement, whitening_matrix<2>(record)));
}

std::unique_ptr<ceres::CostFunction> StereoDepthFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  return std::make_unique<ceres::AutoDiffCostFunction<StereoReprojectionResidual, 2, 1>>(
      new StereoReprojectionResidual(record.measurement, whitening_matrix<2>(record)));
}

}  // namespace fmc
