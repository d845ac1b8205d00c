// Progress of a long run on stderr: one line redrawn in place on a terminal,
// a plain line every tenth of the way otherwise (logs, CI), nothing if quiet.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>

namespace fmc {

class ProgressLine {
 public:
  ProgressLine(std::string label, std::string unit, bool quiet)
      : label_(std::move(label)),
        unit_(std::move(unit)),
        quiet_(quiet),
        terminal_(isatty(fileno(stderr)) != 0) {}

  // `done` of `total` finished; `detail` is appended (e.g. a current error).
  void update(std::size_t done, std::size_t total, const std::string& detail = "") const {
    if (quiet_ || total == 0) return;
    const std::size_t percent = 100 * done / total;
    if (terminal_) {
      std::fprintf(stderr, "\r%s: %s %zu/%zu (%3zu%%)%s%s", label_.c_str(), unit_.c_str(), done,
                   total, percent, detail.empty() ? "" : "  ", detail.c_str());
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done == total || 10 * done >= next_tenth_ * total) {
      // Callers report every few units: print once per tenth crossed.
      next_tenth_ = 10 * done / total + 1;
      std::fprintf(stderr, "%s: %s %zu/%zu (%zu%%)%s%s\n", label_.c_str(), unit_.c_str(), done,
                   total, percent, detail.empty() ? "" : "  ", detail.c_str());
    }
  }

 private:
  std::string label_, unit_;
  bool quiet_, terminal_;
  mutable std::size_t next_tenth_ = 1;
};

}  // namespace fmc
