#include "factors/pose_factors.hpp"

namespace fmc {
namespace {

Eigen::Quaterniond measured_quaternion(const FactorRecord& record) {
  const auto& m = record.measurement;
  return Eigen::Quaterniond(m[6], m[3], m[4], m[5]).normalized();
}

}  // namespace

std::unique_ptr<ceres::CostFunction> RelativePoseFactor::create_cost(const FactorRecord& record) const {
  validate_record(*this, record);
  const Eigen::Vector3d dp(record.measurement[0], record.measurement[1], record.measurement[2]);
  return std::make_unique<ceres::AutoDiffCostFunction<RelativePoseResidual, 6, 7, 7>>(
      new RelativePoseResidual(dp, measured_quaternion(record), whitening_matrix<6>(record)));
}

std::unique_ptr<ceres::CostFunction> AbsolutePoseFactor::create_cost(const FactorRecord& record) const {
  validate_record(*this, record);
  const Eigen::Vector3d p(record.measurement[0], record.measurement[1], record.measurement[2]);
  return std::make_unique<ceres::AutoDiffCostFunction<AbsolutePoseResidual, 6, 7>>(
      new AbsolutePoseResidual(p, measured_quaternion(record), whitening_matrix<6>(record)));
}

}  // namespace fmc
