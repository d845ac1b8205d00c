#include "core/tag_map.hpp"

#include <cmath>
#include <set>

#include "core/output_file.hpp"

namespace fmc {

bool TagMap::find(int tag_id, std::size_t* bundle_index, std::size_t* tag_index) const {
  for (std::size_t b = 0; b < bundles.size(); ++b) {
    for (std::size_t t = 0; t < bundles[b].tags.size(); ++t) {
      if (bundles[b].tags[t].id == tag_id) {
        *bundle_index = b;
        *tag_index = t;
        return true;
      }
    }
  }
  return false;
}

Pose read_xyz_quaternion(const ConfigNode& node, const std::vector<std::string>& extra_keys) {
  std::vector<std::string> allowed = {"x", "y", "z", "qw", "qx", "qy", "qz"};
  allowed.insert(allowed.end(), extra_keys.begin(), extra_keys.end());
  node.expect_keys(allowed);
  const Eigen::Vector3d p(node.get<double>("x"), node.get<double>("y"), node.get<double>("z"));
  const Eigen::Quaterniond q(node.get<double>("qw"), node.get<double>("qx"), node.get<double>("qy"),
                             node.get<double>("qz"));
  if (std::abs(q.norm() - 1.0) > 1e-3) {
    node.fail("quaternion (qw, qx, qy, qz) must have unit norm, got norm " +
              std::to_string(q.norm()));
  }
  return Pose(p, q.normalized());
}

TagMap read_tag_map(const ConfigNode& root) {
  root.expect_keys({"tag_family", "tag_bundles"});
  TagMap map;
  map.family = root.get_or<std::string>("tag_family", "tag36h11");
  // The detector and the tags' patterns (frontends/tag36h11_pattern.hpp) are tag36h11's.
  if (map.family != "tag36h11")
    root["tag_family"].fail("'" + map.family + "' is not supported (only tag36h11)");
  std::set<int> ids;
  std::set<std::string> names;
  for (const auto& bundle_node : root["tag_bundles"].elements()) {
    bundle_node.expect_keys({"name", "world_pose", "installation_sigma", "layout"});
    TagBundle bundle;
    bundle.name = bundle_node.get<std::string>("name");
    if (!names.insert(bundle.name).second)
      bundle_node["name"].fail("duplicate bundle name '" + bundle.name + "'");
    bundle.T_world_bundle = read_xyz_quaternion(bundle_node["world_pose"]);
    if (const auto sigma = bundle_node.find("installation_sigma")) {
      sigma->expect_keys({"position_m", "rotation_rad"});
      bundle.installation_sigma_position_m = sigma->get_or<double>("position_m", 0.0);
      bundle.installation_sigma_rotation_rad = sigma->get_or<double>("rotation_rad", 0.0);
      if (bundle.installation_sigma_position_m < 0.0 ||
          bundle.installation_sigma_rotation_rad < 0.0) {
        sigma->fail("sigmas must not be negative");
      }
    }
    for (const auto& tag_node : bundle_node["layout"].elements()) {
      TagInBundle tag;
      tag.id = tag_node.get<int>("id");
      tag.size_m = tag_node.get<double>("size");
      if (tag.id < 0) tag_node["id"].fail("tag id must not be negative");
      // The black square's side in metres: 1 mm to 100 m (a size in another
      // unit is caught here; IPPE finds no pose for a tag of 1e-9 m).
      if (!(tag.size_m >= 1e-3 && tag.size_m <= 100.0))
        tag_node["size"].fail("tag size must be between 0.001 and 100 (metres)");
      if (!ids.insert(tag.id).second) {
        tag_node["id"].fail("tag id " + std::to_string(tag.id) + " appears twice in the map");
      }
      tag.T_bundle_tag = read_xyz_quaternion(tag_node, {"id", "size"});
      bundle.tags.push_back(tag);
    }
    if (bundle.tags.empty()) bundle_node["layout"].fail("a bundle needs at least one tag");
    map.bundles.push_back(bundle);
  }
  return map;
}

TagMap read_tag_map_file(const std::string& path) {
  return read_tag_map(ConfigNode::load_file(path));
}

}  // namespace fmc

#include <cstdio>
#include <memory>

namespace fmc {

void write_tag_map_file(const std::string& path, const TagMap& map) {
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "w"));
  if (!f) throw ConfigError(path + ": cannot open for writing");
  const auto pose = [](const Pose& T) {
    char buffer[512];
    std::snprintf(buffer, sizeof(buffer),
                  "x: %.17g, y: %.17g, z: %.17g, qw: %.17g, qx: %.17g, qy: %.17g, qz: %.17g",
                  T.p.x(), T.p.y(), T.p.z(), T.q.w(), T.q.x(), T.q.y(), T.q.z());
    return std::string(buffer);
  };
  std::fprintf(f.get(), "tag_family: %s\ntag_bundles:\n", map.family.c_str());
  for (const auto& b : map.bundles) {
    std::fprintf(f.get(), "  - name: %s\n    world_pose: {%s}\n", b.name.c_str(),
                 pose(b.T_world_bundle).c_str());
    std::fprintf(f.get(),
                 "    installation_sigma: {position_m: %.17g, rotation_rad: %.17g}\n    layout:\n",
                 b.installation_sigma_position_m, b.installation_sigma_rotation_rad);
    for (const auto& t : b.tags) {
      std::fprintf(f.get(), "      - {id: %d, size: %.17g, %s}\n", t.id, t.size_m,
                   pose(t.T_bundle_tag).c_str());
    }
  }
  check_output(f.get(), path);
}

}  // namespace fmc
