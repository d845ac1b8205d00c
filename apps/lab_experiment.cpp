#include "apps/lab_experiment.hpp"

#include <atomic>
#include <cmath>
#include <fstream>
#include <future>
#include <map>
#include <mutex>
#include <sstream>

#include "core/delimited_file.hpp"
#include "core/error.hpp"
#include "core/output_file.hpp"

namespace fmc {

LabConfig read_lab_config(const ConfigNode& root) {
  root.expect_keys({"camera", "distances_m", "angles_deg", "hold_s", "cases", "scene", "render",
                    "atm", "seed", "threads", "min_frames_fraction"});
  LabConfig c;
  const ConfigNode camera = root["camera"];
  camera.expect_keys({"camchain", "rate_hz"});
  c.cameras =
      read_camchain_file(resolve_path(root.directory(), camera.get<std::string>("camchain")));
  if (c.cameras.cameras.size() < 2) camera["camchain"].fail("the stereo rig needs cam0 and cam1");
  c.rate_hz = camera.get_or("rate_hz", c.rate_hz);
  if (!(c.rate_hz > 0.0)) camera["rate_hz"].fail("must be positive");
  if (const auto d = root.find("distances_m")) c.distances_m = d->as_numbers();
  if (const auto a = root.find("angles_deg")) c.angles_deg = a->as_numbers();
  for (const double d : c.distances_m) {
    if (!(d > 0.3)) root["distances_m"].fail("distances must be over 0.3 m");
  }
  for (const double a : c.angles_deg) {
    if (a < 0.0 || a > 75.0) root["angles_deg"].fail("angles must be within 0-75 degrees");
  }
  c.hold_s = root.get_or("hold_s", c.hold_s);
  if (!(c.hold_s > 0.0)) root["hold_s"].fail("must be positive");
  if (const auto cases = root.find("cases")) {
    c.cases.clear();
    for (const auto& e : cases->elements()) c.cases.push_back(read_atm_case(e));
    if (c.cases.empty()) cases->fail("name at least one case");
  }
  if (const auto s = root.find("scene")) {
    s->expect_keys({"tag_size_m", "tag_gap_m", "tag_height_m"});
    c.scene.tag_size_m = s->get_or("tag_size_m", c.scene.tag_size_m);
    c.scene.tag_gap_m = s->get_or("tag_gap_m", c.scene.tag_gap_m);
    c.scene.tag_height_m = s->get_or("tag_height_m", c.scene.tag_height_m);
  }
  if (const auto r = root.find("render")) c.render = read_render_settings(*r);
  if (const auto a = root.find("atm")) c.atm = read_atm_settings(*a);
  c.seed = static_cast<unsigned long long>(root.get_or("seed", 1));
  c.min_frames_fraction = root.get_or("min_frames_fraction", c.min_frames_fraction);
  if (c.min_frames_fraction < 0.0 || c.min_frames_fraction > 1.0)
    root["min_frames_fraction"].fail("expected 0 to 1");
  c.threads = root.get_or("threads", c.threads);
  if (c.threads < 1) root["threads"].fail("must be at least 1");
  return c;
}

namespace {

struct Station {
  double distance_m, angle_deg;
};

struct Scene {
  BridgeWorld world;
  std::unique_ptr<BridgeRenderer> renderer;
};

class Accumulator {
 public:
  void add(const Eigen::Vector2d& error) {
    sum_ += error;
    sum_sq_ += error.cwiseProduct(error);
    ae_ += 0.5 * (std::abs(error.x()) + std::abs(error.y()));
    ++n_;
  }
  void fill(LabResult* r) const {
    r->frames_used = n_;
    if (n_ == 0) return;
    const Eigen::Vector2d mean = sum_ / n_;
    const Eigen::Vector2d variance = (sum_sq_ / n_ - mean.cwiseProduct(mean)).cwiseMax(0.0);
    r->err_x_m = std::abs(mean.x());
    r->err_y_m = std::abs(mean.y());
    r->std_x_m = std::sqrt(variance.x());
    r->std_y_m = std::sqrt(variance.y());
    r->ae_mean_m = ae_ / n_;
  }

 private:
  Eigen::Vector2d sum_ = Eigen::Vector2d::Zero(), sum_sq_ = Eigen::Vector2d::Zero();
  double ae_ = 0.0;
  int n_ = 0;
};

}  // namespace

std::vector<LabResult> run_lab_experiment(const LabConfig& c, const LabProgress& progress) {
  // Two scenes: the single tag (Case 1) and the bundle (Cases 2-4).
  Scene scenes[2];
  for (int single = 0; single < 2; ++single) {
    LabSceneConfig sc = c.scene;
    sc.single_tag = single == 1;
    scenes[single].world = make_lab_world(sc);
    scenes[single].renderer = std::make_unique<BridgeRenderer>(scenes[single].world, c.render);
  }
  const CameraModel models[2] = {CameraModel(c.cameras.cameras[0]),
                                 CameraModel(c.cameras.cameras[1])};
  const Eigen::Vector3d rig_in_body = 0.5 * (c.cameras.cameras[0].T_cam_imu.inverse().p +
                                             c.cameras.cameras[1].T_cam_imu.inverse().p);
  std::vector<std::unique_ptr<AtmEstimator>> estimators;
  for (const AtmCase k : c.cases) {
    AtmSettings s = c.atm;
    s.estimator = k;
    const int scene = k == AtmCase::kSingleTag ? 1 : 0;
    estimators.push_back(
        std::make_unique<AtmEstimator>(s, c.cameras, scenes[scene].world.mapped_tags));
  }
  std::vector<Station> stations;
  for (const double d : c.distances_m) {
    for (const double a : c.angles_deg) stations.push_back({d, a});
  }
  const int frames = std::max(1, static_cast<int>(std::lround(c.hold_s * c.rate_hz)));
  std::vector<std::vector<LabResult>> per_station(stations.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex progress_mutex;
  const auto worker = [&] {
    const TagDetector detectors[2] = {TagDetector(c.atm.detector), TagDetector(c.atm.detector)};
    for (std::size_t s = next++; s < stations.size(); s = next++) {
      const Station& st = stations[s];
      const Pose truth =
          lab_station(c.scene, st.distance_m, st.angle_deg * M_PI / 180.0, rig_in_body);
      const Eigen::Vector2d truth_xy = lab_xy(c.scene, truth.p);
      // The scene is static: render the radiance once per scene and camera.
      cv::Mat radiance[2][2];
      for (int scene = 0; scene < 2; ++scene) {
        for (int cam = 0; cam < 2; ++cam)
          radiance[scene][cam] = scenes[scene].renderer->render_radiance(
              models[cam],
              truth * c.cameras.cameras[static_cast<std::size_t>(cam)].T_cam_imu.inverse(), 0.0);
      }
      std::vector<Accumulator> acc(c.cases.size());
      for (int f = 0; f < frames; ++f) {
        std::vector<TagDetection> detections[2][2];
        cv::Mat images[2][2];
        for (int scene = 0; scene < 2; ++scene) {
          for (int cam = 0; cam < 2; ++cam) {
            const unsigned long long seed =
                c.seed * 0x9E3779B97F4A7C15ull ^ (s * 1000003ull + f * 4ull + scene * 2ull + cam);
            images[scene][cam] = scenes[scene].renderer->expose(radiance[scene][cam], seed);
            detections[scene][cam] = detectors[cam].detect(images[scene][cam]);
          }
        }
        for (std::size_t k = 0; k < c.cases.size(); ++k) {
          const int scene = c.cases[k] == AtmCase::kSingleTag ? 1 : 0;
          const AtmMeasurement m = estimators[k]->estimate(
              f, detections[scene][0], detections[scene][1], &images[scene][0], &images[scene][1]);
          if (m.accepted()) acc[k].add(lab_xy(c.scene, m.T_world_body.p) - truth_xy);
        }
      }
      for (std::size_t k = 0; k < c.cases.size(); ++k) {
        LabResult r;
        r.estimator = c.cases[k];
        r.distance_m = st.distance_m;
        r.angle_deg = st.angle_deg;
        r.frames = frames;
        acc[k].fill(&r);
        per_station[s].push_back(r);
      }
      const std::size_t finished = ++done;
      if (progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        progress(finished, stations.size());
      }
    }
  };
  std::vector<std::future<void>> workers;
  for (int t = 0; t < c.threads; ++t) workers.push_back(std::async(std::launch::async, worker));
  for (auto& w : workers) w.get();
  std::vector<LabResult> results;
  for (const auto& rs : per_station) results.insert(results.end(), rs.begin(), rs.end());
  return results;
}

void write_lab_results_csv(const std::string& path, const std::vector<LabResult>& results) {
  std::ofstream out = open_output(path);
  out << "case,distance_m,angle_deg,err_x_m,err_y_m,std_x_m,std_y_m,ae_mean_m,frames_used,frames\n";
  out.precision(6);
  for (const auto& r : results) {
    out << to_string(r.estimator) << ',' << r.distance_m << ',' << r.angle_deg << ',';
    for (const double v : {r.err_x_m, r.err_y_m, r.std_x_m, r.std_y_m, r.ae_mean_m}) {
      if (std::isfinite(v)) out << v;
      out << ',';
    }
    out << r.frames_used << ',' << r.frames << '\n';
  }
  check_output(out, path);
}

std::vector<LabResult> read_lab_results_csv(const std::string& path) {
  DelimitedFile file(path, ',');
  std::vector<LabResult> out;
  while (file.next()) {
    if (file.fields()[0] == "case") continue;  // the header
    file.expect_at_least(10,
                         "case, distance_m, angle_deg, err_x_m, err_y_m, std_x_m, std_y_m, "
                         "ae_mean_m, frames_used, frames");
    LabResult r;
    const auto named = atm_case_named(file.fields()[0]);
    if (!named) file.fail("unknown case '" + file.fields()[0] + "'");
    r.estimator = *named;
    r.distance_m = file.number(1, "distance_m");
    r.angle_deg = file.number(2, "angle_deg");
    r.frames_used = static_cast<int>(file.number(8, "frames_used"));
    // Empty errors: a station where no frame was used (and only there).
    const auto error_field = [&](std::size_t i, const char* what) {
      if (file.fields()[i].empty() && r.frames_used == 0) return static_cast<double>(NAN);
      return file.number(i, what);
    };
    r.err_x_m = error_field(3, "err_x_m");
    r.err_y_m = error_field(4, "err_y_m");
    r.std_x_m = error_field(5, "std_x_m");
    r.std_y_m = error_field(6, "std_y_m");
    r.ae_mean_m = error_field(7, "ae_mean_m");
    r.frames = static_cast<int>(file.number(9, "frames"));
    out.push_back(r);
  }
  return out;
}

std::string lab_summary_json(const LabConfig& c, const std::vector<LabResult>& results,
                             std::string* table) {
  // Per case: mean per-frame AE by distance (over angles) and overall, the
  // worst error of the hold mean at the farthest distance, frames used.
  struct CaseFigures {
    std::map<double, std::pair<double, int>> by_distance;
    double total = 0.0, worst_far = 0.0;
    int n = 0, used = 0, frames = 0, unmeasured = 0;
  };
  std::map<AtmCase, CaseFigures> figures;
  const double far =
      c.distances_m.empty() ? 0.0 : *std::max_element(c.distances_m.begin(), c.distances_m.end());
  for (const auto& r : results) {
    CaseFigures& f = figures[r.estimator];
    f.used += r.frames_used;
    f.frames += r.frames;
    if (r.frames_used < std::max(1.0, c.min_frames_fraction * r.frames)) {
      ++f.unmeasured;
      continue;
    }
    {
      auto& [sum, n] = f.by_distance[r.distance_m];
      sum += r.ae_mean_m;
      ++n;
      f.total += r.ae_mean_m;
      ++f.n;
    }
    if (r.distance_m == far) f.worst_far = std::max({f.worst_far, r.err_x_m, r.err_y_m});
  }
  const auto mean_at = [&](AtmCase k, double d) {
    const auto& bd = figures[k].by_distance;
    const auto it = bd.find(d);
    return it == bd.end() || it->second.second == 0 ? NAN : it->second.first / it->second.second;
  };
  const auto overall = [&](AtmCase k) {
    return figures[k].n ? figures[k].total / figures[k].n : NAN;
  };
  std::ostringstream json, text;
  json.precision(6);
  text.precision(4);
  json << "{\n  \"cases\": {";
  text << "case            mean AE [m]  by distance [m]:";
  for (const double d : c.distances_m) text << "  " << d << " m";
  text << "   worst @" << far << " m   frames used   stations unmeasured\n";
  bool first = true;
  for (const AtmCase k : c.cases) {
    const CaseFigures& f = figures[k];
    json << (first ? "" : ",") << "\n    \"" << to_string(k) << "\": {\"mean_ae_m\": " << overall(k)
         << ", \"worst_error_at_max_distance_m\": " << f.worst_far
         << ", \"frames_used\": " << f.used << ", \"frames\": " << f.frames
         << ", \"mean_ae_by_distance_m\": {";
    first = false;
    char line[160];
    std::snprintf(line, sizeof(line), "%-15s %10.4f   %16s", to_string(k), overall(k), "");
    text << line;
    bool first_d = true;
    for (const double d : c.distances_m) {
      json << (first_d ? "" : ", ") << "\"" << d << "\": " << mean_at(k, d);
      first_d = false;
      std::snprintf(line, sizeof(line), "  %6.4f", mean_at(k, d));
      text << line;
    }
    std::snprintf(line, sizeof(line), "   %9.4f   %d/%d   %d\n", f.worst_far, f.used, f.frames,
                  f.unmeasured);
    text << line;
    json << "}}";
  }
  json << "\n  },\n  \"min_frames_fraction\": " << c.min_frames_fraction << ",\n  \"claims\": {";
  // The paper's qualitative results (Sec. 4.1.2) and this project's for Case 4.
  const auto has = [&](AtmCase k) { return figures.count(k) > 0 && figures[k].n > 0; };
  std::vector<std::pair<std::string, std::string>> claims;
  const auto ratio = [&](AtmCase a, AtmCase b) { return overall(a) / overall(b); };
  if (has(AtmCase::kSingleTag) && has(AtmCase::kBundleMono)) {
    claims.push_back(
        {"case2_over_case1", std::to_string(ratio(AtmCase::kBundleMono, AtmCase::kSingleTag))});
  }
  if (has(AtmCase::kBundleMono) && has(AtmCase::kBundleStereo)) {
    claims.push_back(
        {"case3_below_case2",
         overall(AtmCase::kBundleStereo) < overall(AtmCase::kBundleMono) ? "true" : "false"});
  }
  if (has(AtmCase::kBundleStereo)) {
    claims.push_back({"case3_worst_at_max_distance_below_0.1_m",
                      figures[AtmCase::kBundleStereo].worst_far < 0.1 ? "true" : "false"});
  }
  if (has(AtmCase::kBundleStereo) && has(AtmCase::kJoint)) {
    // Case 4 against Case 3 on the stations both measured (Case 3's gate
    // leaves some unmeasured; comparing over different stations is unfair).
    const auto measured = [&](const LabResult& r) {
      return r.frames_used >= std::max(1.0, c.min_frames_fraction * r.frames);
    };
    std::map<std::pair<double, double>, const LabResult*> stereo;
    for (const auto& r : results) {
      if (r.estimator == AtmCase::kBundleStereo && measured(r))
        stereo[{r.distance_m, r.angle_deg}] = &r;
    }
    std::map<double, std::pair<double, double>> sums;  // distance -> (joint, stereo)
    for (const auto& r : results) {
      if (r.estimator != AtmCase::kJoint || !measured(r)) continue;
      const auto it = stereo.find({r.distance_m, r.angle_deg});
      if (it == stereo.end()) continue;
      sums[r.distance_m].first += r.ae_mean_m;
      sums[r.distance_m].second += it->second->ae_mean_m;
    }
    bool below = !sums.empty();
    for (const auto& [d, s] : sums) below = below && s.first < s.second;
    claims.push_back({"case4_below_case3_at_every_distance", below ? "true" : "false"});
    const auto at_far = sums.find(far);
    claims.push_back({"case4_over_case3_at_max_distance",
                      at_far == sums.end()
                          ? "null"
                          : std::to_string(at_far->second.first / at_far->second.second)});
  }
  first = true;
  text << "\n";
  for (const auto& [name, value] : claims) {
    json << (first ? "" : ",") << "\n    \"" << name << "\": " << value;
    first = false;
    text << "  " << name << ": " << value << "\n";
  }
  json << "\n  }\n}\n";
  if (table != nullptr) *table = text.str();
  return json.str();
}

}  // namespace fmc
