// svio.frontend: the KLT frontend's settings, and the keyframe parallax
// statistic they choose.
#include <algorithm>
#include <numeric>
#include <string>

#include "frontends/stereo_klt_tracker.hpp"

namespace fmc {

KltTrackerSettings read_klt_tracker_settings(const ConfigNode& n) {
  n.expect_keys({"max_features", "min_features", "grid", "min_distance_px", "quality_level",
                 "window_px", "pyramid_levels", "forward_backward_px", "ransac_px",
                 "detection_level", "noise_factor", "min_eigen_ratio", "redistribute_quota",
                 "edge_noise_ratio", "stereo_matching", "independent_back_check",
                 "stereo_min_baseline_information", "stereo_epipolar_snap", "keyframe"});
  KltTrackerSettings s;
  s.max_features = n.get_or("max_features", s.max_features);
  s.min_features = n.get_or("min_features", s.min_features);
  if (s.max_features < 8) n["max_features"].fail("must be at least 8");
  if (s.min_features < 0 || s.min_features > s.max_features)
    n["min_features"].fail("must be between 0 and max_features");
  if (const auto g = n.find("grid")) {
    const auto v = g->as_numbers(2);
    s.grid_rows = static_cast<int>(v[0]);
    s.grid_cols = static_cast<int>(v[1]);
    if (s.grid_rows < 1 || s.grid_cols < 1 || v[0] != s.grid_rows || v[1] != s.grid_cols)
      g->fail("expected [rows, cols], positive integers");
  }
  s.min_distance_px = n.get_or("min_distance_px", s.min_distance_px);
  s.quality_level = n.get_or("quality_level", s.quality_level);
  s.detection_level = n.get_or("detection_level", s.detection_level);
  if (s.detection_level < 0 || s.detection_level > 3) n["detection_level"].fail("expected 0 to 3");
  s.noise_factor = n.get_or("noise_factor", s.noise_factor);
  if (!(s.noise_factor >= 0.0)) n["noise_factor"].fail("must not be negative");
  s.min_eigen_ratio = n.get_or("min_eigen_ratio", s.min_eigen_ratio);
  s.redistribute_quota = n.get_or("redistribute_quota", s.redistribute_quota);
  s.edge_noise_ratio = n.get_or("edge_noise_ratio", s.edge_noise_ratio);
  if (!(s.edge_noise_ratio >= 0.0 && s.edge_noise_ratio <= 1.0))
    n["edge_noise_ratio"].fail("expected 0 to 1");
  if (!(s.min_eigen_ratio >= 0.0 && s.min_eigen_ratio <= 1.0))
    n["min_eigen_ratio"].fail("expected 0 to 1");
  s.window_px = n.get_or("window_px", s.window_px);
  if (s.window_px < 5 || s.window_px % 2 == 0) n["window_px"].fail("must be odd, 5 or more");
  s.pyramid_levels = n.get_or("pyramid_levels", s.pyramid_levels);
  s.forward_backward_px = n.get_or("forward_backward_px", s.forward_backward_px);
  s.ransac_px = n.get_or("ransac_px", s.ransac_px);
  s.independent_back_check = n.get_or("independent_back_check", s.independent_back_check);
  s.stereo_min_baseline_information =
      n.get_or("stereo_min_baseline_information", s.stereo_min_baseline_information);
  s.stereo_epipolar_snap = n.get_or("stereo_epipolar_snap", s.stereo_epipolar_snap);
  if (const auto m = n.find("stereo_matching")) {
    const std::string v = m->as<std::string>();
    if (v == "bootstrap") {
      s.stereo_matching = KltTrackerSettings::StereoMatching::kBootstrap;
    } else if (v == "every_frame") {
      s.stereo_matching = KltTrackerSettings::StereoMatching::kEveryFrame;
    } else {
      m->fail("expected bootstrap or every_frame, got '" + v + "'");
    }
  }
  if (const auto k = n.find("keyframe")) {
    k->expect_keys(
        {"parallax_px", "min_track_ratio", "rotation_compensated", "parallax", "parallax_trim"});
    if (const auto statistic = k->find("parallax")) {
      using Statistic = KltTrackerSettings::ParallaxStatistic;
      const std::string v = statistic->as<std::string>();
      if (v == "mean") {
        s.keyframe_parallax_statistic = Statistic::kMean;
      } else if (v == "median") {
        s.keyframe_parallax_statistic = Statistic::kMedian;
      } else if (v == "trimmed_mean") {
        s.keyframe_parallax_statistic = Statistic::kTrimmedMean;
      } else {
        statistic->fail("expected mean, median or trimmed_mean, got '" + v + "'");
      }
    }
    if (const auto trim = k->find("parallax_trim")) {
      s.keyframe_parallax_trim = trim->as<double>();
      if (!(s.keyframe_parallax_trim >= 0.0 && s.keyframe_parallax_trim < 0.5))
        trim->fail("expected a fraction in [0, 0.5)");
    }
    s.keyframe_rotation_compensated =
        k->get_or("rotation_compensated", s.keyframe_rotation_compensated);
    s.keyframe_parallax_px = k->get_or("parallax_px", s.keyframe_parallax_px);
    s.keyframe_min_track_ratio = k->get_or("min_track_ratio", s.keyframe_min_track_ratio);
  }
  return s;
}

double keyframe_parallax(std::vector<double> per_feature_px,
                         const KltTrackerSettings::ParallaxStatistic statistic, const double trim) {
  using Statistic = KltTrackerSettings::ParallaxStatistic;
  if (per_feature_px.empty()) return 0.0;
  if (statistic == Statistic::kMedian) {
    const auto middle = per_feature_px.begin() + per_feature_px.size() / 2;
    std::nth_element(per_feature_px.begin(), middle, per_feature_px.end());
    return *middle;
  }
  auto first = per_feature_px.begin(), last = per_feature_px.end();
  if (statistic == Statistic::kTrimmedMean) {
    const auto dropped =
        static_cast<std::ptrdiff_t>(trim * static_cast<double>(per_feature_px.size()));
    std::sort(first, last);
    first += dropped;
    last -= dropped;
  }
  double sum = 0.0;
  for (auto it = first; it != last; ++it) sum += *it;
  return sum / static_cast<double>(last - first);
}

}  // namespace fmc
