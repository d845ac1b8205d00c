#include "core/trajectory_io.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/delimited_file.hpp"
#include "core/error.hpp"
#include "core/output_file.hpp"

namespace fmc {
namespace {

void check_not_decreasing(const DelimitedFile& file, const Trajectory& trajectory, TimeNs t) {
  // Repeated stamps occur in real logs (EuRoC V1_02 estimates) and are kept;
  // a stamp that goes back is an error.
  if (!trajectory.empty() && t < trajectory.back().t) {
    file.fail("timestamp " + format_seconds(t) + " s is before the previous one (" +
              format_seconds(trajectory.back().t) + " s); stamps must not decrease");
  }
}

Pose make_pose(const DelimitedFile& file, const double* xyz, double qw, double qx, double qy,
               double qz) {
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  const Eigen::Vector3d p(xyz[0], xyz[1], xyz[2]);
  if (const std::string problem = recorded_pose_problem(p, q); !problem.empty()) file.fail(problem);
  return Pose(p, q);
}

}  // namespace

bool file_exists(const std::string& path) { return std::ifstream(path).good(); }

Trajectory read_tum(const std::string& path) {
  DelimitedFile file(path, ' ');
  Trajectory trajectory;
  static const char* const kNames[] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  while (file.next()) {
    if (file.size() != 8)
      file.fail("expected 8 values 't x y z qx qy qz qw', got " + std::to_string(file.size()));
    const TimeNs t = file.seconds(0);
    double v[7];
    for (int i = 0; i < 7; ++i) v[i] = file.number(i + 1, kNames[i + 1]);
    check_not_decreasing(file, trajectory, t);
    trajectory.push_back({t, make_pose(file, v, v[6], v[3], v[4], v[5])});
  }
  return trajectory;
}

Trajectory read_euroc_csv(const std::string& path) {
  DelimitedFile file(path, ',');
  Trajectory trajectory;
  static const char* const kNames[] = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
  while (file.next()) {
    if (file.size() < 8) {
      file.fail("expected at least 8 columns 't[ns], x, y, z, qw, qx, qy, qz', got " +
                std::to_string(file.size()));
    }
    const TimeNs t = file.nanoseconds(0);
    double v[7];
    for (int i = 0; i < 7; ++i) v[i] = file.number(i + 1, kNames[i + 1]);
    check_not_decreasing(file, trajectory, t);
    trajectory.push_back({t, make_pose(file, v, v[3], v[4], v[5], v[6])});
  }
  return trajectory;
}

Trajectory read_trajectory(const std::string& path) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0)
    return read_euroc_csv(path);
  DelimitedFile probe(path, ' ');
  if (!probe.next()) return {};
  return probe.fields().front().find(',') != std::string::npos ? read_euroc_csv(path)
                                                               : read_tum(path);
}

TumWriter::TumWriter(const std::string& path, bool append)
    : path_(path), file_(std::fopen(path.c_str(), append ? "a" : "w")) {
  if (!file_) throw InputError(path + ": cannot open for writing (" + std::strerror(errno) + ")");
}

void TumWriter::write(TimeNs t, const Pose& pose) {
  const Eigen::Quaterniond q = pose.q.normalized();
  std::fprintf(file_.get(), "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", format_seconds(t).c_str(),
               pose.p.x(), pose.p.y(), pose.p.z(), q.x(), q.y(), q.z(), q.w());
  check_output(file_.get(), path_);  // flushed: a run that stops keeps every pose so far
}

void TumWriter::write(const Trajectory& trajectory) {
  for (const auto& s : trajectory) {
    const Eigen::Quaterniond q = s.pose.q.normalized();
    std::fprintf(file_.get(), "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                 format_seconds(s.t).c_str(), s.pose.p.x(), s.pose.p.y(), s.pose.p.z(), q.x(),
                 q.y(), q.z(), q.w());
  }
  check_output(file_.get(), path_);
}

void write_tum(const std::string& path, const Trajectory& trajectory) {
  TumWriter(path).write(trajectory);
}

CovarianceTable read_covariance_sidecar(const std::string& path) {
  DelimitedFile file(path, ' ');
  CovarianceTable table;
  while (file.next()) {
    if (file.size() != 7 && file.size() != 37) {
      file.fail("expected 't' and 6 (diagonal) or 36 (full) covariance values, got " +
                std::to_string(file.size() - 1));
    }
    const TimeNs t = file.seconds(0);
    Matrix6d cov = Matrix6d::Zero();
    if (file.size() == 7) {
      for (int i = 0; i < 6; ++i) cov(i, i) = file.number(i + 1, "a variance");
    } else {
      for (int i = 0; i < 36; ++i) cov(i / 6, i % 6) = file.number(i + 1, "a covariance");
    }
    if ((cov - cov.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + cov.cwiseAbs().maxCoeff())) {
      file.fail("covariance is not symmetric");
    }
    if (cov.ldlt().info() != Eigen::Success || (cov.ldlt().vectorD().array() <= 0.0).any()) {
      file.fail("covariance is not positive definite");
    }
    if (!table.emplace(t, cov).second) file.fail("duplicate timestamp " + file.fields()[0]);
  }
  return table;
}

void write_covariance_line(std::ostream& out, TimeNs t, const Matrix6d& covariance) {
  out << format_seconds(t);
  char buffer[32];
  for (int i = 0; i < 36; ++i) {
    std::snprintf(buffer, sizeof(buffer), " %.12g", covariance(i / 6, i % 6));
    out << buffer;
  }
  out << '\n';
}

void write_covariance_sidecar(const std::string& path, const std::vector<TimeNs>& stamps,
                              const std::vector<Matrix6d>& covariances) {
  std::ofstream out = open_output(path);
  out << "# t var_x var_y var_z var_rx var_ry var_rz  (or 36 values, row-major)\n";
  char buffer[32];
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    const Matrix6d& c = covariances[i];
    const bool diagonal = (c - Matrix6d(c.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
    if (!diagonal) {
      write_covariance_line(out, stamps[i], c);
      continue;
    }
    out << format_seconds(stamps[i]);
    for (int r = 0; r < 6; ++r) {
      std::snprintf(buffer, sizeof(buffer), " %.12g", c(r, r));
      out << buffer;
    }
    out << "\n";
  }
  check_output(out, path);
}

void write_T_world_IR(const std::string& path, const Pose& T_world_IR) {
  std::ofstream out = open_output(path);
  out.precision(12);
  out << "# T_world_IR: maps points of the initial reference frame IR into the world frame\n"
      << T_world_IR.matrix() << "\n";
  check_output(out, path);
}

}  // namespace fmc
