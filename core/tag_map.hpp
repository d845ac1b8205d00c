// The AprilTag map: bundles in the apriltag_ros `tag_bundles` style (per-tag
// id, size and pose in the bundle frame), each extended with its world pose
// T_world_bundle and an optional installation uncertainty.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/pose.hpp"

namespace fmc {

struct TagInBundle {
  int id = 0;
  double size_m = 0.0;  // edge length of the black square
  Pose T_bundle_tag;
};

struct TagBundle {
  std::string name;
  Pose T_world_bundle;
  double installation_sigma_position_m = 0.0;
  double installation_sigma_rotation_rad = 0.0;
  std::vector<TagInBundle> tags;
};

struct TagMap {
  std::string family = "tag36h11";
  std::vector<TagBundle> bundles;

  // Bundle index and tag index of a tag id, or false when the id is not mapped.
  bool find(int tag_id, std::size_t* bundle_index, std::size_t* tag_index) const;
};

// A pose written as {x, y, z, qw, qx, qy, qz}; the quaternion must be unit
// length within 1e-3 and is normalised.
Pose read_xyz_quaternion(const ConfigNode& node, const std::vector<std::string>& extra_keys = {});

TagMap read_tag_map(const ConfigNode& root);
TagMap read_tag_map_file(const std::string& path);

}  // namespace fmc

namespace fmc {

// Writes the map in the format read_tag_map_file reads (17 significant digits).
void write_tag_map_file(const std::string& path, const TagMap& map);

}  // namespace fmc
