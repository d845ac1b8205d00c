#include "sim/bridge_world.hpp"

#include <algorithm>
#include <random>

#include "core/so3.hpp"

namespace fmc {

// A bundle of 2 x 2 tags: centres +-(size + gap) / 2, ids row-major from the
// top left as seen from the front (x right, y up, z out of the face).
TagBundle make_tag_bundle(const std::string& name, const Pose& T_world_bundle, int first_id,
                          double size, double gap) {
  TagBundle bundle;
  bundle.name = name;
  bundle.T_world_bundle = T_world_bundle;
  const double offset = 0.5 * (size + gap);
  const double xs[] = {-offset, offset, -offset, offset};
  const double ys[] = {offset, offset, -offset, -offset};
  for (int i = 0; i < 4; ++i) {
    TagInBundle tag;
    tag.id = first_id + i;
    tag.size_m = size;
    tag.T_bundle_tag = Pose(Eigen::Vector3d(xs[i], ys[i], 0.0), Eigen::Quaterniond::Identity());
    bundle.tags.push_back(tag);
  }
  return bundle;
}

// A face looking along -x (towards a drone flying +x): z_b = -x, x_b = -y, y_b = z.
Eigen::Quaterniond facing_minus_x() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = Eigen::Vector3d::UnitZ();
  R.col(2) = -Eigen::Vector3d::UnitX();
  return Eigen::Quaterniond(R);
}

BridgeWorldConfig read_bridge_world_config(const ConfigNode& n) {
  n.expect_keys({"spans",
                 "span_m",
                 "pier_height_m",
                 "pier_column_m",
                 "pier_cap_depth_m",
                 "deck_width_m",
                 "girders",
                 "girder_depth_m",
                 "deck_thickness_m",
                 "river_start_m",
                 "river_width_m",
                 "river_flow_mps",
                 "trees",
                 "tag_height_m",
                 "tag_size_m",
                 "tag_gap_m",
                 "takeoff",
                 "tagged_piers",
                 "installation_sigma_m",
                 "installation_sigma_rad",
                 "seed"});
  BridgeWorldConfig c;
  c.spans = n.get_or("spans", c.spans);
  c.span_m = n.get_or("span_m", c.span_m);
  c.pier_height_m = n.get_or("pier_height_m", c.pier_height_m);
  c.pier_column_m = n.get_or("pier_column_m", c.pier_column_m);
  c.pier_cap_depth_m = n.get_or("pier_cap_depth_m", c.pier_cap_depth_m);
  c.deck_width_m = n.get_or("deck_width_m", c.deck_width_m);
  c.girders = n.get_or("girders", c.girders);
  c.girder_depth_m = n.get_or("girder_depth_m", c.girder_depth_m);
  c.deck_thickness_m = n.get_or("deck_thickness_m", c.deck_thickness_m);
  c.river_start_m = n.get_or("river_start_m", c.river_start_m);
  c.river_width_m = n.get_or("river_width_m", c.river_width_m);
  c.river_flow_mps = n.get_or("river_flow_mps", c.river_flow_mps);
  if (c.river_flow_mps < 0.0) n["river_flow_mps"].fail("must not be negative (0: still water)");
  c.trees = n.get_or("trees", c.trees);
  c.tag_height_m = n.get_or("tag_height_m", c.tag_height_m);
  c.tag_size_m = n.get_or("tag_size_m", c.tag_size_m);
  c.tag_gap_m = n.get_or("tag_gap_m", c.tag_gap_m);
  if (const auto t = n.find("takeoff")) {
    const auto v = t->as_numbers(3);
    c.takeoff = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (const auto piers = n.find("tagged_piers")) {
    for (const auto& item : piers->elements()) {
      const int pier = item.as<int>();
      if (pier < 1 || pier >= c.spans)
        item.fail("no pier " + std::to_string(pier) + " (piers are 1.." +
                  std::to_string(c.spans - 1) + ")");
      c.tagged_piers.push_back(pier);
    }
  }
  c.installation_sigma_m = n.get_or("installation_sigma_m", c.installation_sigma_m);
  c.installation_sigma_rad = n.get_or("installation_sigma_rad", c.installation_sigma_rad);
  c.seed = static_cast<unsigned long long>(n.get_or("seed", 1));
  if (c.spans < 1) n["spans"].fail("needs at least one span");
  if (c.girders < 1) n["girders"].fail("needs at least one girder");
  return c;
}

BridgeWorld make_bridge_world(const BridgeWorldConfig& c) {
  BridgeWorld w;
  w.config = c;
  std::mt19937_64 rng(c.seed);
  const double length = c.spans * c.span_m;
  const double half_deck = 0.5 * c.deck_width_m;
  const double cap_top = c.pier_height_m + c.pier_cap_depth_m;
  const double deck_bottom = cap_top + c.girder_depth_m;
  const double column_y = 0.3 * c.deck_width_m;
  const double hc = 0.5 * c.pier_column_m;

  // Piers: two columns and a cap at every interior support.
  for (int i = 1; i < c.spans; ++i) {
    const double x = i * c.span_m;
    for (const double y : {-column_y, column_y}) {
      w.boxes.push_back(
          {{x - hc, y - hc, 0.0}, {x + hc, y + hc, c.pier_height_m}, Material::kConcrete});
    }
    w.boxes.push_back({{x - 0.75, -half_deck + 0.2, c.pier_height_m},
                       {x + 0.75, half_deck - 0.2, cap_top},
                       Material::kConcrete});
  }
  // Abutments at both ends, girders (web and bottom flange) and the deck.
  w.boxes.push_back(
      {{-1.5, -half_deck - 1.0, 0.0}, {0.0, half_deck + 1.0, deck_bottom}, Material::kConcrete});
  w.boxes.push_back({{length, -half_deck - 1.0, 0.0},
                     {length + 1.5, half_deck + 1.0, deck_bottom},
                     Material::kConcrete});
  for (int g = 0; g < c.girders; ++g) {
    const double y = -half_deck + (g + 0.5) * c.deck_width_m / c.girders;
    w.boxes.push_back({{0.0, y - 0.3, cap_top},
                       {length, y + 0.3, cap_top + 0.2},
                       Material::kConcrete});  // flange
    w.boxes.push_back({{0.0, y - 0.1, cap_top + 0.2},
                       {length, y + 0.1, deck_bottom},
                       Material::kConcrete});  // web
  }
  w.boxes.push_back({{-1.5, -half_deck, deck_bottom},
                     {length + 1.5, half_deck, deck_bottom + c.deck_thickness_m},
                     Material::kConcrete});
  // The river: a water strip across the valley floor (the ground plane is
  // material kGround elsewhere; the strip sits 1 cm above it).
  w.boxes.push_back({{c.river_start_m, -60.0, -0.5},
                     {c.river_start_m + c.river_width_m, 60.0, 0.01},
                     Material::kWater});
  // Trees beside the bridge, of varied size, clear of the flight corridor.
  std::uniform_real_distribution<double> along(-10.0, length + 10.0), side(9.0, 25.0),
      size(1.5, 4.0);
  for (int i = 0; i < c.trees; ++i) {
    double x = along(rng);
    if (x > c.river_start_m - 2.0 && x < c.river_start_m + c.river_width_m + 2.0)
      x += c.river_width_m + 4.0;
    const double y = (i % 2 == 0 ? 1.0 : -1.0) * side(rng);
    const double crown = size(rng);
    const double trunk = 0.6 * crown + 1.0;
    w.boxes.push_back(
        {{x - 0.15, y - 0.15, 0.0}, {x + 0.15, y + 0.15, trunk + crown * 0.5}, Material::kBark});
    w.spheres.push_back({{x, y, trunk + crown}, crown, Material::kFoliage});
  }

  // Tag bundles: in front of the take-off point, then on the -x face of each
  // pier's first column, tag_height_m above ground.
  int next_id = 0;
  const Eigen::Quaterniond q_face = facing_minus_x();
  w.true_tags.bundles.push_back(
      make_tag_bundle("takeoff", Pose(c.takeoff + Eigen::Vector3d(2.5, 0.0, 0.6), q_face), next_id,
                      c.tag_size_m, c.tag_gap_m));
  next_id += 4;
  for (int i = 1; i < c.spans; ++i) {
    if (!c.tagged_piers.empty() &&
        std::find(c.tagged_piers.begin(), c.tagged_piers.end(), i) == c.tagged_piers.end())
      continue;
    const Eigen::Vector3d on_face(i * c.span_m - hc - 0.005, -column_y, c.tag_height_m);
    w.true_tags.bundles.push_back(make_tag_bundle(
        "pier_" + std::to_string(i), Pose(on_face, q_face), next_id, c.tag_size_m, c.tag_gap_m));
    next_id += 4;
  }
  // A stand for the take-off bundle.
  const Eigen::Vector3d stand = w.true_tags.bundles.front().T_world_bundle.p;
  w.boxes.push_back({{stand.x() + 0.01, stand.y() - 0.3, 0.0},
                     {stand.x() + 0.06, stand.y() + 0.3, stand.z() + 0.3},
                     Material::kBark});
  // Each bundle is one textured quad (the printed sheet): two tags per side,
  // each with its one-cell white border, and a 1 cm white margin.
  const double half_extent =
      0.5 * (c.tag_size_m + c.tag_gap_m) + 0.5 * c.tag_size_m + c.tag_size_m / 8.0 + 0.01;
  for (std::size_t b = 0; b < w.true_tags.bundles.size(); ++b) {
    w.quads.push_back({w.true_tags.bundles[b].T_world_bundle, half_extent, half_extent,
                       Material::kTag, static_cast<int>(b)});
  }
  // The map as surveyed: the true poses with installation error.
  w.mapped_tags = w.true_tags;
  std::normal_distribution<double> normal(0.0, 1.0);
  for (auto& bundle : w.mapped_tags.bundles) {
    bundle.installation_sigma_position_m = c.installation_sigma_m;
    bundle.installation_sigma_rotation_rad = c.installation_sigma_rad;
    if (c.installation_sigma_m > 0.0 || c.installation_sigma_rad > 0.0) {
      Vector6d delta;
      for (int k = 0; k < 3; ++k) delta[k] = c.installation_sigma_m * normal(rng);
      for (int k = 3; k < 6; ++k) delta[k] = c.installation_sigma_rad * normal(rng);
      bundle.T_world_bundle = boxplus(bundle.T_world_bundle, delta);
    }
  }
  return w;
}

}  // namespace fmc
