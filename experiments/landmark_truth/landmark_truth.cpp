// Scores an SVIO landmark log (`fmc-svil svio ... --sim CONFIG --landmark-log`)
// against the simulator's truth: for each landmark of each keyframe's window,
// the true depth along its anchor ray (the renderer's ray cast from the true
// camera pose at the anchor frame) beside the estimated one. Prints the ratio
// estimated / true by true depth, split by how the depth is measured (stereo
// only, stereo and later views, two views without stereo), and with
// --per-keyframe one line per keyframe solve. A landmark on a depth edge (a
// silhouette: the true depth within a pixel of its ray spans more than 1.5x)
// is counted apart, its truth being ambiguous at the tracker's accuracy.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "experiments/benchmark_arguments.hpp"
#include "sim/flight_simulation.hpp"

namespace {

constexpr const char* kUsage =
    "usage: landmark_truth SIM_CONFIG SEED LANDMARKS_CSV [T0_S=0] [T1_S=1e9] [--per-keyframe]\n"
    "                      [--rows CSV]\n"
    "Estimated against true landmark depth of an SVIO landmark log (fmc-svil svio --sim\n"
    "SIM_CONFIG --sim-set seed=SEED --landmark-log), keyframes between T0_S and T1_S of\n"
    "flight time: ratio estimated / true by true depth and by how the depth is measured;\n"
    "landmarks on a depth edge (true depth within 1 px spans over 1.5x) counted apart.\n"
    "--rows CSV writes each landmark row with its true depth, kind and edge flag.\n";

struct Row {
  double t_s = 0.0, anchor_s = 0.0, bearing_x = 0.0, bearing_y = 0.0, depth_m = 0.0, rms_px = 0.0;
  long id = 0;
  int other_frames = 0, right_views = 0;
};

Row parse_row(const std::string& line, const std::string& file, long number) {
  std::stringstream cells(line);
  std::vector<double> v;
  std::string cell;
  while (std::getline(cells, cell, ',')) {
    char* end = nullptr;
    v.push_back(std::strtod(cell.c_str(), &end));
    if (cell.empty() || *end != '\0' || !std::isfinite(v.back()))
      throw std::runtime_error(file + ":" + std::to_string(number) + ": '" + cell +
                               "' is not a number");
  }
  if (v.size() != 12)
    throw std::runtime_error(file + ":" + std::to_string(number) + ": expected 12 values, got " +
                             std::to_string(v.size()));
  Row r;
  r.t_s = v[0];
  r.id = static_cast<long>(v[1]);
  r.anchor_s = v[2];
  r.bearing_x = v[3];
  r.bearing_y = v[4];
  r.depth_m = v[5];
  r.other_frames = static_cast<int>(v[9]);
  r.right_views = static_cast<int>(v[10]);
  r.rms_px = v[11];
  return r;
}

double percentile(std::vector<double> v, double q) {
  const auto at = v.begin() + static_cast<long>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

}  // namespace

int main(int argc, char** argv) try {
  using namespace fmc;
  if (bench::help_requested(argc, argv, kUsage)) return 0;
  std::vector<char*> positional = {argv[0]};
  bool per_keyframe = false;
  std::string rows_file;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--per-keyframe") {
      per_keyframe = true;
    } else if (std::string(argv[i]) == "--rows" && i + 1 < argc) {
      rows_file = argv[++i];
    } else {
      positional.push_back(argv[i]);
    }
  }
  const int n = static_cast<int>(positional.size());
  if (n < 4) throw std::invalid_argument("give SIM_CONFIG SEED LANDMARKS_CSV (--help)");
  char** args = positional.data();
  const int seed = bench::integer_argument(n, args, 2, "SEED", 1, 0, 1 << 30);
  const double t0 = bench::number_argument(n, args, 4, "T0_S", 0.0, 0.0, 1e9);
  const double t1 = bench::number_argument(n, args, 5, "T1_S", 1e9, 0.0, 1e9);
  // The seed as the run's --sim-set seed=N set it: the same world and flight.
  const SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(args[1], {ConfigOverride{"seed", std::to_string(seed)}}));

  const std::string file = args[3];
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot be read");
  std::string line;
  if (!std::getline(in, line) || line.rfind("t_s,id,anchor_t_s", 0) != 0)
    throw std::runtime_error(file + ":1: not a landmark log (header t_s,id,anchor_t_s,...)");
  const double epoch_s = static_cast<double>(config.epoch_ns) * 1e-9;
  std::vector<Row> rows;
  double last_s = 0.0;
  for (long number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    Row r = parse_row(line, file, number);
    r.t_s -= epoch_s;
    r.anchor_s -= epoch_s;
    if (r.t_s < last_s)
      throw std::runtime_error(file + ":" + std::to_string(number) + ": time goes back");
    last_s = r.t_s;
    if (r.t_s >= t0 && r.t_s <= t1) rows.push_back(r);
  }
  if (rows.empty()) throw std::runtime_error(file + ": no keyframe between T0_S and T1_S");

  const SimulatedFlight flight(config, std::min(t1, rows.back().t_s) + 1.0);
  const BridgeRenderer renderer(flight.world(), config.render);
  const CameraModel left_camera(config.cameras.cameras[0]);
  // One pixel in normalized coordinates at the image centre.
  const double pixel_n = (left_camera.from_pixel({1, 0}) - left_camera.from_pixel({0, 0})).norm();
  constexpr std::array<double, 9> kEdges = {0, 5, 10, 15, 20, 30, 50, 100, 1e12};
  // [kind][bucket] ratios; kind: 0 stereo only, 1 stereo and later views, 2 two views.
  std::array<std::array<std::vector<double>, kEdges.size() - 1>, 3> ratios;
  std::vector<double> keyframe_ratios;
  std::ofstream rows_out;
  if (!rows_file.empty()) {
    rows_out.open(rows_file);
    if (!rows_out) throw std::runtime_error(rows_file + ": cannot be written");
    rows_out << "t_s,id,anchor_t_s,depth_m,true_depth_m,other_frames,right_views,rms_px,kind,"
                "depth_edge\n";
  }
  const auto write_row = [&](const Row& r, double true_depth, int kind, bool edge) {
    if (!rows_out.is_open()) return;
    rows_out << r.t_s << ',' << r.id << ',' << r.anchor_s << ',' << r.depth_m << ',' << true_depth
             << ',' << r.other_frames << ',' << r.right_views << ',' << r.rms_px << ',' << kind
             << ',' << edge << '\n';
  };
  long sky = 0, on_edge = 0, on_edge_too_near = 0, too_near_total = 0;
  const auto flush_keyframe = [&](double t_s) {
    if (!per_keyframe || keyframe_ratios.empty()) return;
    const auto too_near = std::count_if(keyframe_ratios.begin(), keyframe_ratios.end(),
                                        [](double r) { return r < 0.67; });
    std::printf(
        "%9.2f s: %3zu landmarks, %3ld under 0.67 of their depth, ratio p10 %.2f median %.2f\n",
        t_s, keyframe_ratios.size(), static_cast<long>(too_near), percentile(keyframe_ratios, 0.1),
        percentile(keyframe_ratios, 0.5));
    keyframe_ratios.clear();
  };
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    const auto f = static_cast<std::size_t>(std::lround(r.anchor_s * config.camera_rate_hz));
    if (f >= flight.frames()) throw std::runtime_error(file + ": anchor beyond the flight");
    const Pose T_world_left = flight.camera_pose(f, 0);
    const auto depth_at = [&](double dx, double dy) {
      const Eigen::Vector3d ray(r.bearing_x + dx, r.bearing_y + dy, 1.0);
      const auto d = renderer.distance_along(T_world_left.p, T_world_left.q * ray.normalized());
      return d ? *d / ray.norm() : 1e12;
    };
    const double true_depth = depth_at(0.0, 0.0);
    const int kind = r.right_views == 0 ? 2 : (r.other_frames > 0 ? 1 : 0);
    if (true_depth >= 1e12) {
      ++sky;
    } else {
      double nearest = true_depth, farthest = true_depth;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const double d = depth_at(dx * pixel_n, dy * pixel_n);
          nearest = std::min(nearest, d);
          farthest = std::max(farthest, d);
        }
      }
      const double ratio = r.depth_m / true_depth;
      too_near_total += ratio < 0.67;
      write_row(r, true_depth, kind, farthest > 1.5 * nearest);
      if (farthest > 1.5 * nearest) {
        ++on_edge;
        on_edge_too_near += ratio < 0.67;
        if (i + 1 == rows.size() || rows[i + 1].t_s != r.t_s) flush_keyframe(r.t_s);
        continue;
      }
      const auto bucket =
          std::upper_bound(kEdges.begin(), kEdges.end(), true_depth) - kEdges.begin() - 1;
      ratios[static_cast<std::size_t>(kind)][static_cast<std::size_t>(bucket)].push_back(ratio);
      keyframe_ratios.push_back(ratio);
    }
    if (i + 1 == rows.size() || rows[i + 1].t_s != r.t_s) flush_keyframe(r.t_s);
  }
  std::printf("%zu landmark rows, %ld with no surface on their ray (sky)\n", rows.size(), sky);
  std::printf(
      "%ld on a depth edge (true depth within 1 px spans over 1.5x; not in the table), %ld of "
      "the %ld under 0.67 of their depth\n",
      on_edge, on_edge_too_near, too_near_total);
  std::printf("estimated / true depth: median (10th-90th percentile) [landmark rows]\n");
  std::printf("%-14s %-28s %-28s %-28s\n", "true depth", "stereo only", "stereo + later views",
              "two views, no stereo");
  for (std::size_t b = 0; b + 1 < kEdges.size(); ++b) {
    const std::string label =
        bench::distance_label(kEdges[b], kEdges[b + 1], b + 2 == kEdges.size());
    std::printf("%-14s", label.c_str());
    for (int kind = 0; kind < 3; ++kind) {
      const auto& v = ratios[static_cast<std::size_t>(kind)][b];
      char cell[40] = "-";
      if (v.size() >= 5)
        std::snprintf(cell, sizeof cell, "%.2f (%.2f-%.2f) [%zu]", percentile(v, 0.5),
                      percentile(v, 0.1), percentile(v, 0.9), v.size());
      std::printf(" %-28s", cell);
    }
    std::printf("\n");
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "landmark_truth: %s\n", e.what());
  return 1;
}
