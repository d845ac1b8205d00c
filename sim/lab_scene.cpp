#include "sim/lab_scene.hpp"

namespace fmc {
namespace {

// The target's centre: on the wall's face x = 0 (the wall fills x > 0).
Eigen::Vector3d target(const LabSceneConfig& c) { return {-0.002, 0.0, c.tag_height_m}; }

}  // namespace

BridgeWorld make_lab_world(const LabSceneConfig& c) {
  BridgeWorld w;
  w.config.spans = 0;  // no bridge: nothing is "under the deck"
  w.config.trees = 0;
  w.boxes.push_back({{0.0, -6.0, 0.0}, {0.3, 6.0, 3.0}, Material::kConcrete});
  const Pose T_world_target(target(c), facing_minus_x());
  TagBundle bundle = make_tag_bundle("lab", T_world_target, 0, c.tag_size_m, c.tag_gap_m);
  double half_extent = 0.5 * (c.tag_size_m + c.tag_gap_m) + 0.5 * c.tag_size_m;
  if (c.single_tag) {
    bundle.tags.resize(1);
    bundle.tags[0].T_bundle_tag = Pose();
    half_extent = 0.5 * c.tag_size_m;
  }
  w.true_tags.bundles = {bundle};
  w.mapped_tags = w.true_tags;
  // The printed sheet: the tags' one-cell white border and a 1 cm margin.
  half_extent += c.tag_size_m / 8.0 + 0.01;
  w.quads.push_back({T_world_target, half_extent, half_extent, Material::kTag, 0});
  return w;
}

Pose lab_station(const LabSceneConfig& c, double distance_m, double angle_rad,
                 const Eigen::Vector3d& rig_in_body) {
  const Eigen::Vector3d towards(-std::cos(angle_rad), std::sin(angle_rad), 0.0);
  const Eigen::Vector3d z = -towards;                              // optical axis
  const Eigen::Vector3d x = (-Eigen::Vector3d::UnitZ()).cross(z);  // right; y is down
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  const Pose T_world_rig(target(c) + distance_m * towards, Eigen::Quaterniond(R));
  return T_world_rig * Pose(-rig_in_body, Eigen::Quaterniond::Identity());
}

Eigen::Vector2d lab_xy(const LabSceneConfig& c, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d d = p_world - target(c);
  return {d.y(), -d.x()};
}

}  // namespace fmc
