// What `run` and `svio` record of SVIO per frame: DIR/frames.csv (the
// frontend's account, the state, the window's health and its signals), one
// log line per change of health, and the time spent in each health state for
// metrics.json.
#pragma once

#include <fstream>
#include <optional>
#include <string>

#include "graph/svio/svio_odometry.hpp"

namespace fmc {

class SvioFrameLog {
 public:
  // Writes the header (not when appending: a resumed run); throws when it cannot.
  explicit SvioFrameLog(const std::string& path, bool append = false);
  void write(const SvioEstimate& e);
  void flush();  // an Error naming the file when a write failed

 private:
  std::string path_;
  std::ofstream out_;
};

class SvioHealthTally {
 public:
  // `log` prints how SVIO started and each change of health as one line on
  // stderr.
  explicit SvioHealthTally(bool log = true) : log_(log) {}
  void set_log(bool log) { log_ = log; }
  // Each frame's interval since the previous one counts to its health.
  void add(const SvioEstimate& e);
  double seconds(SvioHealth health) const { return seconds_[static_cast<int>(health)]; }
  long restarts() const { return restarts_; }
  long rebuilds() const { return rebuilds_; }
  long changes() const { return changes_; }
  // {"ok_s", "degraded_s", "diverged_s", "restarts", "rebuilds", "changes"}
  std::string json() const;

 private:
  bool log_;
  std::optional<TimeNs> last_t_;
  SvioHealth last_ = SvioHealth::kOk;
  double seconds_[3] = {0.0, 0.0, 0.0};
  long restarts_ = 0, rebuilds_ = 0, changes_ = 0;
};

}  // namespace fmc
