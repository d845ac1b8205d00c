#include "factors/anchored_bundle_tag_factor.hpp"

#include <cmath>

namespace fmc {

Pose anchor_pose(const std::array<double, 4>& anchor) {
  Eigen::Vector3d p;
  Eigen::Quaterniond q;
  anchor_transform(anchor.data(), &p, &q);
  return Pose(p, q);
}

std::array<double, 4> anchor_from_pose(const Pose& T_world_IR) {
  // The heading of IR's x axis in the world's horizontal plane.
  const Eigen::Vector3d x = T_world_IR.q * Eigen::Vector3d::UnitX();
  return {T_world_IR.p.x(), T_world_IR.p.y(), T_world_IR.p.z(), std::atan2(x.y(), x.x())};
}

std::unique_ptr<ceres::CostFunction> AnchoredBundleTagFactor::create_cost(
    const FactorRecord& record) const {
  validate_record(*this, record);
  const BundleTagCornerResidual corner(BundleTagMeasurement::decode(record.measurement),
                                       whitening_matrix<2>(record));
  return std::make_unique<ceres::AutoDiffCostFunction<AnchoredBundleTagResidual, 2, 7, 4>>(
      new AnchoredBundleTagResidual(corner));
}

}  // namespace fmc
