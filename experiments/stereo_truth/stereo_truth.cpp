// Scores the SVIO frontend's left-right matches on a simulated flight against
// the simulator's truth: for every feature seen in both images, the true point
// on its left ray (the renderer's ray cast from the true left camera pose)
// projected into the true right camera, and the measured right pixel's offset
// from it. The offset along x is the disparity error that sets a stereo
// landmark's depth (at 35 m the whole disparity is 1.2 px). Prints its
// distribution by true depth, for matches made this frame (new features)
// and kept from the last one, with points on a depth edge (the true depth
// within a pixel spans over 1.5x: a silhouette) apart; --rows FILE writes
// every match. It also scores the left stream's tracks in time: each
// track's pixel against the true projection of the point it started on (the
// drift KLT accumulates), by track age, distance and the tracking window's
// eigenvalue ratio (edges slide along themselves). --rotation-check RAD
// renders the frame at T0_S, and again turned by RAD about the camera's y axis, and
// tracks corners between the two from their true pixels: a renderer whose
// pixels follow the geometry gives ~0 there, one that draws steps fixed to
// the pixel grid does not (sim/bridge_renderer.hpp, antialias_shading).
// The frontend settings come from the pipeline (svio.frontend)
// with --set overrides, so a change to the matcher is judged here in a
// minute instead of by a whole SVIO run.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "experiments/benchmark_arguments.hpp"
#include "frontends/stereo_epipolar.hpp"
#include "frontends/stereo_klt_tracker.hpp"
#include "sim/flight_simulation.hpp"
#include "sim/render_consistency.hpp"

namespace {

constexpr const char* kUsage =
    "usage: stereo_truth PIPELINE SIM_CONFIG SEED T0_S T1_S [--set KEY=VALUE ...] [--rows FILE]\n"
    "                    [--draw PNG] [--rotation-check RAD]\n"
    "Left-right matches of the SVIO frontend (PIPELINE's svio.frontend, with --set overrides)\n"
    "on the flight of SIM_CONFIG with seed SEED, frames from T0_S to T1_S of flight time\n"
    "(tracking starts 2 s before), against the true right pixel of each feature's true\n"
    "point: the error along x (disparity) and y by true depth, for new and kept matches.\n"
    "--draw writes the last frame's left and right images side by side with each match\n"
    "(green: disparity within 0.5 px, yellow: 0.5-2 px, red: beyond; circles: new).\n"
    "Left tracks in time are scored against the true pixel of the point each started on.\n"
    "--rotation-check RAD: only render the frame at T0_S and again turned by RAD about the\n"
    "camera's y axis (a yaw), and track corners between the two from their true pixels.\n";

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto at = v.begin() + static_cast<long>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

struct Tally {
  std::vector<double> dx_values, abs_dx, abs_dy;
  long over_half = 0, over_one = 0, over_two = 0;
  void add(double dx, double dy) {
    dx_values.push_back(dx);
    abs_dx.push_back(std::abs(dx));
    abs_dy.push_back(std::abs(dy));
    over_half += std::abs(dx) > 0.5;
    over_one += std::abs(dx) > 1.0;
    over_two += std::abs(dx) > 2.0;
  }
  void print(const char* label) const {
    const double n = static_cast<double>(abs_dx.size());
    if (abs_dx.size() < 5) {
      std::printf("  %-22s %6zu\n", label, abs_dx.size());
      return;
    }
    std::printf(
        "  %-22s %6zu  |dx| median %.3f p90 %.3f p99 %.2f  >0.5 %5.1f%% >1 %5.1f%% >2 %5.1f%%  "
        "|dy| p90 %.3f  dx median %+.3f\n",
        label, abs_dx.size(), percentile(abs_dx, 0.5), percentile(abs_dx, 0.9),
        percentile(abs_dx, 0.99), 100.0 * over_half / n, 100.0 * over_one / n, 100.0 * over_two / n,
        percentile(abs_dy, 0.9), percentile(dx_values, 0.5));
  }
};

// --rotation-check: the offsets of the turned view's corners from their true
// pixels (sim/render_consistency.hpp).
void rotation_check(const fmc::BridgeRenderer& renderer, const fmc::CameraModel& camera,
                    const fmc::Pose& T_world_cam, double t_s, double rad) {
  Tally tally;
  for (const Eigen::Vector2d& e :
       fmc::turned_view_corner_offsets(renderer, camera, T_world_cam, t_s, rad, 11))
    tally.add(e.x(), e.y());
  std::printf("rotation check at %.2f s, turned %.4f rad (%.1f px at the centre):\n", t_s, rad,
              rad * camera.focal_x());
  tally.print("corners, |dx| off truth");
}

}  // namespace

int main(int argc, char** argv) try {
  using namespace fmc;
  if (bench::help_requested(argc, argv, kUsage)) return 0;
  std::vector<char*> positional = {argv[0]};
  std::vector<ConfigOverride> overrides;
  std::string rows_file, draw_file;
  double blur_sigma = 0.0, rotation_rad = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" || a == "--rows" || a == "--draw" || a == "--blur" ||
        a == "--rotation-check") {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value (--help)");
      if (a == "--set") {
        overrides.push_back(ConfigOverride::parse(argv[++i]));
      } else if (a == "--blur") {
        blur_sigma = std::stod(argv[++i]);
      } else if (a == "--rotation-check") {
        rotation_rad = std::stod(argv[++i]);
      } else if (a == "--rows") {
        rows_file = argv[++i];
      } else {
        draw_file = argv[++i];
      }
    } else {
      positional.push_back(argv[i]);
    }
  }
  const int n = static_cast<int>(positional.size());
  if (n < 6) throw std::invalid_argument("give PIPELINE SIM_CONFIG SEED T0_S T1_S (--help)");
  char** args = positional.data();
  const int seed = bench::integer_argument(n, args, 3, "SEED", 1, 0, 1 << 30);
  const double t0 = bench::number_argument(n, args, 4, "T0_S", 0.0, 0.0, 1e5);
  const double t1 = bench::number_argument(n, args, 5, "T1_S", 0.0, t0, 1e5);

  const ConfigNode pipeline = ConfigNode::load_file(args[1], overrides);
  KltTrackerSettings frontend;
  if (const auto svio = pipeline.find("svio")) {
    if (const auto f = svio->find("frontend")) frontend = read_klt_tracker_settings(*f);
  }
  const SimulationConfig config = read_simulation_config(
      ConfigNode::load_file(args[2], {ConfigOverride{"seed", std::to_string(seed)}}));
  const SimulatedFlight flight(config, t1 + 0.5);
  const BridgeRenderer renderer(flight.world(), config.render);
  const CameraModel left(config.cameras.cameras[0]), right(config.cameras.cameras[1]);
  const Pose T_right_left =
      config.cameras.cameras[1].T_cam_imu * config.cameras.cameras[0].T_cam_imu.inverse();
  StereoKltTracker tracker(frontend, left, right, T_right_left);
  if (rotation_rad != 0.0) {
    const auto f = static_cast<std::size_t>(t0 * config.camera_rate_hz);
    rotation_check(renderer, left, flight.camera_pose(f, 0),
                   static_cast<double>(f) / config.camera_rate_hz, rotation_rad);
    return 0;
  }

  std::ofstream rows;
  if (!rows_file.empty()) {
    rows.open(rows_file);
    if (!rows) throw std::runtime_error(rows_file + ": cannot be written");
    rows << "t_s,id,new_match,u,v,u_right,v_right,true_depth_m,edge,window_edge,residual,truth_"
            "residual,brightness,gxx,gxy,gyy,predicted_px,dx_px,dy_px\n";
  }
  constexpr std::array<double, 8> kEdges = {0, 5, 10, 20, 35, 50, 100, 1e12};
  std::array<std::array<Tally, kEdges.size() - 1>, 2> tallies;  // [kept, new][bucket]
  Tally on_edge, all_kept, all_new;
  std::array<Tally, 2> straddling, whole, on_curve,
      on_curve_informative;  // window over a depth edge or not; [kept, new]
  long sky = 0;
  std::map<long, bool> matched_last_frame;
  // Left tracks in time: the true point each started on (ray cast from the
  // true left camera where the track first appears; not on a depth edge).
  std::map<long, Eigen::Vector3d> p_world_start;
  constexpr std::array<int, 5> kAges = {1, 5, 15, 30, 1 << 30};  // frames tracked
  constexpr std::array<double, 6> kRatios = {0, 0.02, 0.05, 0.1, 0.2, 1.01};
  std::array<Tally, kAges.size() - 1> drift_by_age;
  std::array<Tally, kEdges.size() - 1> drift_by_distance;  // 5-14 frames old
  std::array<Tally, kRatios.size() - 1> drift_by_ratio;    // 1-4 frames old
  const auto first = static_cast<std::size_t>(std::max(0.0, t0 - 2.0) * config.camera_rate_hz);
  const auto last =
      std::min(flight.frames() - 1, static_cast<std::size_t>(t1 * config.camera_rate_hz));
  for (std::size_t f = first; f <= last; ++f) {
    auto [image_left, image_right] = flight.render_stereo(f);
    if (blur_sigma > 0.0) {
      cv::GaussianBlur(image_left, image_left, cv::Size(), blur_sigma);
      cv::GaussianBlur(image_right, image_right, cv::Size(), blur_sigma);
    }
    const FrameFeatures features = tracker.track(flight.frame_stamp(f), image_left, image_right);
    std::map<long, bool> matched;
    cv::Mat canvas;
    if (!draw_file.empty() && f == last) {
      cv::Mat both;
      cv::hconcat(image_left, image_right, both);
      cv::cvtColor(both, canvas, cv::COLOR_GRAY2BGR);
    }
    const double t_s = static_cast<double>(f) / config.camera_rate_hz;
    const bool scored = t_s >= t0;
    const Pose T_world_left = flight.camera_pose(f, 0);
    const Pose T_right_world = flight.camera_pose(f, 1).inverse();
    std::map<long, Eigen::Vector3d> p_world_now;
    for (const TrackedFeature& feature : features.features) {
      if (!feature.left) continue;
      const auto started = p_world_start.find(feature.id);
      if (started == p_world_start.end()) {
        // Where it starts: not on a depth edge (the distance within a pixel
        // spanning over 1.5x), where the patch follows one of two layers.
        double nearest = 1e12, farthest = 0.0;
        for (int dv = -1; dv <= 1; ++dv) {
          for (int du = -1; du <= 1; ++du) {
            const auto d = renderer.distance_along(
                T_world_left.p, T_world_left.q * left.ray(*feature.left + Eigen::Vector2d(du, dv)));
            nearest = std::min(nearest, d ? *d : 1e12);
            farthest = std::max(farthest, d ? *d : 1e12);
          }
        }
        const Eigen::Vector3d ray = T_world_left.q * left.ray(*feature.left);
        const auto d = renderer.distance_along(T_world_left.p, ray);
        if (d && farthest <= 1.5 * nearest) p_world_now[feature.id] = T_world_left.p + ray * *d;
        continue;
      }
      p_world_now[feature.id] = started->second;
      const auto expected = left.project(T_world_left.inverse() * started->second);
      if (!scored || !expected) continue;
      const Eigen::Vector2d e = *feature.left - *expected;
      const auto age = static_cast<std::size_t>(
          std::upper_bound(kAges.begin(), kAges.end(), feature.track_length - 1) - kAges.begin() -
          1);
      drift_by_age[age].add(e.x(), e.y());
      if (age == 0) {
        const Eigen::Matrix2d G =
            klt_structure_tensor(image_left, *feature.left, frontend.window_px);
        const Eigen::Vector2d l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(G).eigenvalues();
        const double ratio = l(1) > 0.0 ? l(0) / l(1) : 0.0;
        drift_by_ratio[static_cast<std::size_t>(
                           std::upper_bound(kRatios.begin(), kRatios.end(), ratio) -
                           kRatios.begin() - 1)]
            .add(e.x(), e.y());
      } else if (age == 1) {
        const double distance = (started->second - T_world_left.p).norm();
        drift_by_distance[static_cast<std::size_t>(
                              std::upper_bound(kEdges.begin(), kEdges.end(), distance) -
                              kEdges.begin() - 1)]
            .add(e.x(), e.y());
      }
    }
    p_world_start = std::move(p_world_now);
    for (const TrackedFeature& feature : features.features) {
      if (!feature.left || !feature.right) continue;
      matched[feature.id] = true;
      if (!scored) continue;
      const bool new_match = matched_last_frame.count(feature.id) == 0;
      const auto depth_at = [&](const Eigen::Vector2d& pixel) {
        const Eigen::Vector3d ray_cam = left.ray(pixel);
        const auto d = renderer.distance_along(T_world_left.p, T_world_left.q * ray_cam);
        return d ? *d * ray_cam.z() : 1e12;
      };
      const double depth = depth_at(*feature.left);
      if (depth >= 1e12) {
        ++sky;
        continue;
      }
      double nearest = depth, farthest = depth;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const double d = depth_at(*feature.left + Eigen::Vector2d(du, dv));
          nearest = std::min(nearest, d);
          farthest = std::max(farthest, d);
        }
      }
      const bool edge = farthest > 1.5 * nearest;
      const Eigen::Matrix2d G = klt_structure_tensor(image_left, *feature.left, frontend.window_px);
      // The match moved onto its epipolar curve (frontends/stereo_epipolar.hpp).
      const auto snapped =
          snap_to_epipolar_curve(left, right, T_right_left, *feature.left, *feature.right, G);
      // Over the tracking window (a 5 x 5 grid of its pixels): a corner where
      // a near surface meets a far one matches both disparities at once.
      double window_near = depth, window_far = depth;
      const double half = 0.5 * (frontend.window_px - 1);
      for (int j = -2; j <= 2; ++j) {
        for (int i = -2; i <= 2; ++i) {
          const double d = depth_at(*feature.left + Eigen::Vector2d(i, j) * (half / 2.0));
          window_near = std::min(window_near, d);
          window_far = std::max(window_far, d);
        }
      }
      const bool window_edge = window_far > 1.5 * window_near;
      const Eigen::Vector3d p_world =
          T_world_left.p +
          T_world_left.q * (left.ray(*feature.left) * (depth / left.ray(*feature.left).z()));
      const auto expected = right.project(T_right_world * p_world);
      if (!expected) continue;
      const Eigen::Vector2d e = *feature.right - *expected;
      // The match's photometric residual: mean absolute difference of the
      // two tracking windows (what KLT minimises; its `err` output).
      cv::Mat patch_left, patch_right;
      const cv::Size window_size(frontend.window_px, frontend.window_px);
      cv::getRectSubPix(
          image_left, window_size,
          cv::Point2f(static_cast<float>(feature.left->x()), static_cast<float>(feature.left->y())),
          patch_left, CV_32F);
      cv::getRectSubPix(image_right, window_size,
                        cv::Point2f(static_cast<float>(feature.right->x()),
                                    static_cast<float>(feature.right->y())),
                        patch_right, CV_32F);
      const double residual = cv::mean(cv::abs(patch_left - patch_right))[0];
      cv::Mat patch_truth;
      cv::getRectSubPix(
          image_right, window_size,
          cv::Point2f(static_cast<float>(expected->x()), static_cast<float>(expected->y())),
          patch_truth, CV_32F);
      const double truth_residual = cv::mean(cv::abs(patch_left - patch_truth))[0];
      // KLT's predicted precision along x: noise of both windows through G^-1,
      // with the simulator's sensor noise at the window's brightness.
      const double brightness = cv::mean(patch_left)[0];
      const double noise_variance = std::max(0.0, brightness) * config.render.gain_dn_per_electron +
                                    config.render.read_noise_dn * config.render.read_noise_dn;
      const double predicted_px =
          std::sqrt(2.0 * noise_variance * std::max(0.0, G.inverse()(0, 0)));
      if (edge) {
        on_edge.add(e.x(), e.y());
      } else {
        const auto bucket =
            std::upper_bound(kEdges.begin(), kEdges.end(), depth) - kEdges.begin() - 1;
        tallies[new_match][static_cast<std::size_t>(bucket)].add(e.x(), e.y());
        (new_match ? all_new : all_kept).add(e.x(), e.y());
        (window_edge ? straddling : whole)[new_match].add(e.x(), e.y());
        if (snapped) {
          const Eigen::Vector2d es = snapped->right_px - *expected;
          on_curve[new_match].add(es.x(), es.y());
          if (snapped->information_ratio >= 0.1)
            on_curve_informative[new_match].add(es.x(), es.y());
        }
      }
      if (!canvas.empty()) {
        const double a = std::abs(e.x());
        const cv::Scalar colour = a <= 0.5   ? cv::Scalar(0, 200, 0)
                                  : a <= 2.0 ? cv::Scalar(0, 220, 255)
                                             : cv::Scalar(0, 0, 255);
        const cv::Point pl(static_cast<int>(std::lround(feature.left->x())),
                           static_cast<int>(std::lround(feature.left->y())));
        const cv::Point pr(static_cast<int>(std::lround(feature.right->x())) + image_left.cols,
                           static_cast<int>(std::lround(feature.right->y())));
        if (new_match) {
          cv::circle(canvas, pl, 5, colour, 1);
        } else {
          cv::drawMarker(canvas, pl, colour, cv::MARKER_CROSS, 8);
        }
        cv::drawMarker(canvas, pr, colour, cv::MARKER_CROSS, 8);
      }
      if (rows.is_open()) {
        char line[512];
        std::snprintf(line, sizeof line,
                      "%.4f,%ld,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%d,%.3f,%.3f,%.2f,%.1f,%.1f,%.1f,%."
                      "4f,%.4f,%.4f\n",
                      t_s, feature.id, new_match ? 1 : 0, feature.left->x(), feature.left->y(),
                      feature.right->x(), feature.right->y(), depth, edge ? 1 : 0,
                      window_edge ? 1 : 0, residual, truth_residual, brightness, G(0, 0), G(0, 1),
                      G(1, 1), predicted_px, e.x(), e.y());
        rows << line;
      }
    }
    matched_last_frame = std::move(matched);
    if (!canvas.empty() && !cv::imwrite(draw_file, canvas))
      throw std::runtime_error(draw_file + ": cannot be written");
    if ((f - first) % 60 == 0)
      std::fprintf(stderr, "stereo_truth: frame %zu of %zu..%zu\n", f, first, last);
  }
  std::printf("stereo matches from %.2f s to %.2f s; %ld on rays that reach the sky (not scored)\n",
              t0, t1, sky);
  std::printf("error of the right pixel against the truth (dx: disparity error):\n");
  all_kept.print("kept from last frame");
  all_new.print("new this frame");
  on_edge.print("on a depth edge");
  straddling[0].print("kept, window on edge");
  whole[0].print("kept, window clear");
  straddling[1].print("new, window on edge");
  whole[1].print("new, window clear");
  on_curve[0].print("kept, on the curve");
  on_curve_informative[0].print("kept, curve, info>=0.1");
  on_curve[1].print("new, on the curve");
  on_curve_informative[1].print("new, curve, info>=0.1");
  std::printf("left tracks against their start's true point (dx, dy: drift), by frames tracked:\n");
  for (std::size_t a = 0; a + 1 < kAges.size(); ++a) {
    char label[32];
    if (a + 2 == kAges.size()) {
      std::snprintf(label, sizeof label, "%d+", kAges[a]);
    } else {
      std::snprintf(label, sizeof label, "%d-%d", kAges[a], kAges[a + 1] - 1);
    }
    drift_by_age[a].print(label);
  }
  std::printf("tracks of 1-4 frames, by the window's eigenvalue ratio (under ~0.05: an edge):\n");
  for (std::size_t r = 0; r + 1 < kRatios.size(); ++r) {
    char label[32];
    std::snprintf(label, sizeof label, "%.2f-%.2f", kRatios[r], std::min(1.0, kRatios[r + 1]));
    drift_by_ratio[r].print(label);
  }
  std::printf("tracks of 5-14 frames, by distance of their point:\n");
  for (std::size_t b = 0; b + 1 < kEdges.size(); ++b) {
    const std::string label =
        bench::distance_label(kEdges[b], kEdges[b + 1], b + 2 == kEdges.size());
    drift_by_distance[b].print(label.c_str());
  }
  for (int kind = 0; kind < 2; ++kind) {
    std::printf("%s, by true depth:\n", kind ? "new matches" : "kept matches");
    for (std::size_t b = 0; b + 1 < kEdges.size(); ++b) {
      const std::string label =
          bench::distance_label(kEdges[b], kEdges[b + 1], b + 2 == kEdges.size());
      tallies[static_cast<std::size_t>(kind)][b].print(label.c_str());
    }
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "stereo_truth: %s\n", e.what());
  return 1;
}
