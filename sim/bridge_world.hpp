// The simulated bridge of the paper (Sec. 4.2, Fig. 10): a concrete girder
// bridge with 25 m spans, piers with pier caps, girders under a deck,
// abutments, ground with a river across one span, trees beside it, and a 2x2
// AprilTag bundle on the side of each pier 4 m above ground plus one in front
// of the take-off point. Geometry is a list of simple primitives (boxes,
// quads, spheres, the ground plane); materials are procedural and seeded.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"

namespace fmc {

enum class Material { kConcrete, kGround, kWater, kFoliage, kBark, kTag };

struct BoxPrimitive {
  Eigen::Vector3d min, max;  // axis-aligned
  Material material;
};

struct SpherePrimitive {
  Eigen::Vector3d centre;
  double radius;
  Material material;
};

// A planar rectangle: T_world_quad maps quad-frame points (x, y in the half
// extents, z = 0, z out of the visible face) into the world.
struct QuadPrimitive {
  Pose T_world_quad;
  double half_x, half_y;
  Material material;
  int bundle = -1;  // index into the tag map's bundles for kTag
};

struct BridgeWorldConfig {
  int spans = 5;
  double span_m = 25.0;
  double pier_height_m = 7.5;  // ground to the underside of the pier cap
  double pier_column_m = 1.2;  // square columns
  double pier_cap_depth_m = 1.0;
  double deck_width_m = 8.5;
  int girders = 4;
  double girder_depth_m = 1.2;
  double deck_thickness_m = 0.25;
  double river_start_m = 50.0;  // the river crosses the third span
  double river_width_m = 12.0;
  // The water's texture drifts downstream (along +x, a third of it across)
  // and churns; 0 is still water (an ablation: moving texture is the
  // features a VIO must reject).
  double river_flow_mps = 0.35;
  int trees = 24;
  double tag_height_m = 4.0;
  double tag_size_m = 0.16;
  double tag_gap_m = 0.04;
  Eigen::Vector3d takeoff =
      Eigen::Vector3d(-3.0, 0.0, 0.0);  // world position of the take-off point
  std::vector<int> tagged_piers;        // piers (1 = first) that carry a bundle; empty: all
  double installation_sigma_m = 0.0;  // mapped bundle poses perturbed by this (installation error)
  double installation_sigma_rad = 0.0;
  unsigned long long seed = 1;
};

struct BridgeWorld {
  BridgeWorldConfig config;
  std::vector<BoxPrimitive> boxes;
  std::vector<SpherePrimitive> spheres;
  std::vector<QuadPrimitive> quads;
  TagMap true_tags;    // where the tags are
  TagMap mapped_tags;  // what the map says (with installation error)
};

BridgeWorldConfig read_bridge_world_config(const ConfigNode& node);

// A 2x2 bundle of `size` m tags with `gap` m between them, ids first_id ..
// first_id + 3 (top left, top right, bottom left, bottom right; bundle x right,
// y up, z out of the tags).
TagBundle make_tag_bundle(const std::string& name, const Pose& T_world_bundle, int first_id,
                          double size, double gap);
// The orientation of a tag bundle on a face looking along -x (x right = -y, y up).
Eigen::Quaterniond facing_minus_x();
BridgeWorld make_bridge_world(const BridgeWorldConfig& config);

}  // namespace fmc
