#include "apps/run_resume.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "core/delimited_file.hpp"
#include "core/error.hpp"
#include "core/trajectory_io.hpp"

namespace fmc {
namespace {

std::string read_whole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read (the run to resume writes it)");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A line's stamp: its first field (up to ',' or whitespace) in seconds;
// nothing for a header or comment line.
std::optional<TimeNs> line_stamp(const std::string& line) {
  const std::size_t end = line.find_first_of(", \t");
  return parse_seconds(line.substr(0, end));
}

// One per-frame output: its text and where its whole lines end.
struct LineFile {
  std::string path, text;
  std::size_t whole = 0;  // bytes up to the end of the last line ending in '\n'

  explicit LineFile(std::string file) : path(std::move(file)), text(read_whole(path)) {
    const std::size_t last = text.rfind('\n');
    whole = last == std::string::npos ? 0 : last + 1;
  }
  // The stamp of the last whole line with one.
  std::optional<TimeNs> last_stamp() const {
    std::optional<TimeNs> last;
    for_each_line([&](const std::string& line, std::size_t) {
      if (const auto t = line_stamp(line)) last = t;
    });
    return last;
  }
  // Cuts the file back to its whole lines up to stamp t (headers and
  // comments before them kept).
  void cut_after(TimeNs t) {
    std::size_t keep = 0;
    bool past = false;
    for_each_line([&](const std::string& line, std::size_t end) {
      const auto stamp = line_stamp(line);
      if (stamp && *stamp > t) past = true;
      if (!past) keep = end;
    });
    if (keep == text.size()) return;
    std::error_code error;
    std::filesystem::resize_file(path, keep, error);
    if (error)
      throw Error(path + ": cannot cut back to " + format_seconds(t) + " s (" + error.message() +
                  ")");
    text.resize(keep);
    whole = keep;
  }

 private:
  template <typename Visit>
  void for_each_line(const Visit& visit) const {
    std::size_t begin = 0;
    while (begin < whole) {
      const std::size_t end = text.find('\n', begin);
      visit(text.substr(begin, end - begin), end + 1);
      begin = end + 1;
    }
  }
};

// The frames.csv columns read back (apps/svio_log.cpp writes them): the
// health reason (column 23) may hold commas, so `rebuilt` is read as the
// last field.
constexpr std::size_t kReinitialized = 4, kVelocity = 7, kAccelBias = 10, kGyroBias = 13,
                      kHealth = 22;

SvioHealth health_from(const DelimitedFile& file) {
  const std::string& v = file.fields()[kHealth];
  for (const SvioHealth h : {SvioHealth::kOk, SvioHealth::kDegraded, SvioHealth::kDiverged})
    if (to_string(h) == v) return h;
  file.fail("health '" + v + "' is not ok, degraded or diverged");
}

Eigen::Vector3d vector_at(const DelimitedFile& file, std::size_t i, const char* what) {
  return {file.number(i, what), file.number(i + 1, what), file.number(i + 2, what)};
}

// The last stamp all of `files` hold as a whole line.
TimeNs last_common_stamp(const std::vector<const LineFile*>& files) {
  std::optional<TimeNs> t;
  for (const LineFile* f : files) {
    const auto last = f->last_stamp();
    if (!last)
      throw InputError(f->path + ": no complete frame to resume from (start the run again)");
    t = t ? std::min(*t, *last) : *last;
  }
  return *t;
}

}  // namespace

TimeNs resume_stamp(const std::string& dir) {
  const LineFile svio(dir + "/svio.tum"), svio_cov(dir + "/svio.cov"), frames(dir + "/frames.csv");
  return last_common_stamp({&svio, &svio_cov, &frames});
}

std::string resolved_config_difference(const std::string& logged, const std::string& now) {
  const YAML::Node a = YAML::Load(logged), b = YAML::Load(now);
  const auto emitted = [](const YAML::Node& node) {
    YAML::Emitter out;
    out << node;
    return std::string(out.c_str());
  };
  std::vector<std::string> keys;
  for (const YAML::Node* node : {&a, &b})
    for (const auto& entry : *node) {
      const std::string key = entry.first.as<std::string>();
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
    }
  for (const std::string& key : keys) {
    YAML::Node x = YAML::Clone(a[key]), y = YAML::Clone(b[key]);
    if (key == "run") {
      for (YAML::Node* run : {&x, &y}) {
        if (!run->IsMap()) continue;
        run->remove("git_revision");
        run->remove("command");
      }
    }
    if (emitted(x) != emitted(y)) return key;
  }
  return {};
}

RunResumePoint cut_back_for_resume(const std::string& dir, double warmup_s) {
  LineFile svio(dir + "/svio.tum"), svio_cov(dir + "/svio.cov"), frames(dir + "/frames.csv");
  const TimeNs t = last_common_stamp({&svio, &svio_cov, &frames});
  RunResumePoint point;
  for (LineFile* f : {&svio, &svio_cov, &frames}) f->cut_after(t);
  const bool fusing = file_exists(dir + "/atm.csv");
  if (fusing) {
    LineFile atm_csv(dir + "/atm.csv"), atm(dir + "/atm.tum"), atm_cov(dir + "/atm.cov"),
        online(dir + "/trajectory.tum");
    for (LineFile* f : {&atm_csv, &atm, &atm_cov, &online}) f->cut_after(t);
    point.logged.fixes = read_tum(atm.path);
    if (atm_cov.whole > 0) {
      point.logged.fix_covariance = read_covariance_sidecar(atm_cov.path);
      point.logged.fix_covariance_file = atm_cov.path;
    }
    point.online = read_tum(online.path);
    DelimitedFile rows(atm_csv.path, ',');
    while (rows.next()) {
      if (!line_stamp(rows.fields()[0])) continue;  // the header
      rows.expect_at_least(2, "t_s,verdict,...");
      ++point.atm_verdicts[rows.fields()[1]];
      ++point.atm_frames;
    }
  }
  point.logged.odometry = read_tum(svio.path);
  point.logged.odometry_covariance = read_covariance_sidecar(svio_cov.path);
  point.logged.odometry_covariance_file = svio_cov.path;

  DelimitedFile rows(frames.path, ',');
  std::vector<NavigationState> states;
  while (rows.next()) {
    if (!line_stamp(rows.fields()[0])) continue;  // the header
    rows.expect_at_least(kHealth + 3, "frames.csv's columns (apps/svio_log.cpp)");
    SvioEstimate e;
    e.t = rows.seconds(0);
    e.reinitialized = rows.number(kReinitialized, "reinitialized") != 0.0;
    e.rebuilt = rows.number(rows.size() - 1, "rebuilt") != 0.0;
    e.health.health = health_from(rows);
    if (e.reinitialized) point.logged.restarts.insert(e.t);
    NavigationState s;
    s.t = e.t;
    s.v_IR = vector_at(rows, kVelocity, "velocity");
    s.accel_bias = vector_at(rows, kAccelBias, "accelerometer bias");
    s.gyro_bias = vector_at(rows, kGyroBias, "gyro bias");
    states.push_back(s);
    point.frames.push_back(std::move(e));
  }
  if (states.empty() || point.logged.odometry.empty() ||
      point.logged.odometry.back().t != states.back().t)
    throw InputError(svio.path + ": its last pose (" +
                     (point.logged.odometry.empty()
                          ? std::string("none")
                          : format_seconds(point.logged.odometry.back().t) + " s") +
                     ") is not frames.csv's last frame (" + format_seconds(t) +
                     " s): the two were not written by one run");
  point.state = states.back();
  point.state.T_IR_imu = point.logged.odometry.back().pose;
  // The warm start: the first frame warmup_s before the last (not before the
  // last restart or rebuild: the window began again there), with its pose.
  const TimeNs warm_t = point.state.t - seconds_to_ns(warmup_s);
  std::size_t warm = 0;
  while (warm + 1 < states.size() && states[warm].t < warm_t) ++warm;
  for (std::size_t i = warm + 1; i < states.size(); ++i)
    if (point.frames[i].reinitialized || point.frames[i].rebuilt) warm = i;
  point.warm_start = states[warm];
  const auto pose =
      std::lower_bound(point.logged.odometry.begin(), point.logged.odometry.end(),
                       point.warm_start.t, [](const StampedPose& p, TimeNs t) { return p.t < t; });
  if (pose == point.logged.odometry.end() || pose->t != point.warm_start.t)
    throw InputError(svio.path + ": no pose at frames.csv's frame " +
                     format_seconds(point.warm_start.t) +
                     " s: the two were not written by one run");
  point.warm_start.T_IR_imu = pose->pose;
  return point;
}

}  // namespace fmc
