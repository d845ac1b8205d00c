// The laboratory of the paper's Sec. 4.1 (Fig. 7): a wall with either the
// 2x2 bundle (ids 0-3, 160 mm tags, 40 mm gaps: 360 mm) or the single 160 mm
// tag id 0, centred at the same point, and the floor. Camera stations sit on
// a circle around that point, `distance` m away at `angle` from the wall's
// normal, on one side (symmetry).
#pragma once

#include "sim/bridge_world.hpp"

namespace fmc {

struct LabSceneConfig {
  double tag_size_m = 0.16;
  double tag_gap_m = 0.04;
  double tag_height_m = 1.2;  // centre of the tag (bundle) above the floor
  bool single_tag = false;    // Case 1: tag id 0 alone
};

BridgeWorld make_lab_world(const LabSceneConfig& config);

// The rig (centre between the cameras at `rig_in_body`) at a station, its
// cameras' optical axes (IMU z) towards the target; returns T_world_body.
Pose lab_station(const LabSceneConfig& config, double distance_m, double angle_rad,
                 const Eigen::Vector3d& rig_in_body);

// Lab-frame coordinates of a world point: x along the wall, y away from it.
Eigen::Vector2d lab_xy(const LabSceneConfig& config, const Eigen::Vector3d& p_world);

}  // namespace fmc
