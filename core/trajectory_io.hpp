// Trajectory files: TUM (`t x y z qx qy qz qw`, seconds) and EuRoC/ASL CSV
// (`t[ns], x, y, z, qw, qx, qy, qz, ...`). Bad lines and decreasing stamps are
// errors naming the file and the line; repeated stamps are kept.
#pragma once

#include <cstdio>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "core/pose.hpp"

namespace fmc {

Trajectory read_tum(const std::string& path);
Trajectory read_euroc_csv(const std::string& path);
// TUM unless the file name ends in .csv or its first data line has commas.
Trajectory read_trajectory(const std::string& path);

// Writes a TUM file line by line, flushed after each pose, so a run that stops
// midway leaves a valid file of everything written so far.
class TumWriter {
 public:
  // `append`: after what the file holds (a resumed run).
  explicit TumWriter(const std::string& path, bool append = false);
  void write(TimeNs t, const Pose& pose);
  void write(const Trajectory& trajectory);
  const std::string& path() const { return path_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::string path_;
  std::unique_ptr<std::FILE, FileCloser> file_;
};

void write_tum(const std::string& path, const Trajectory& trajectory);
// DIR/T_world_IR.txt: the 4x4 matrix mapping IR points into the world, with a comment line.
void write_T_world_IR(const std::string& path, const Pose& T_world_IR);

// Covariance sidecar: one line per stamp, `t c1 .. c6` (the diagonal) or
// `t c11 .. c66` (36 values, row-major), order [position, rotation].
using CovarianceTable = std::map<TimeNs, Matrix6d>;
CovarianceTable read_covariance_sidecar(const std::string& path);
// One line of a covariance sidecar, all 36 values ("t c00 c01 ... c55"), to
// 12 significant digits: 6 (the stream default) can make a nearly singular
// covariance indefinite, which the reader refuses.
void write_covariance_line(std::ostream& out, TimeNs t, const Matrix6d& covariance);
void write_covariance_sidecar(const std::string& path, const std::vector<TimeNs>& stamps,
                              const std::vector<Matrix6d>& covariances);

bool file_exists(const std::string& path);

}  // namespace fmc
