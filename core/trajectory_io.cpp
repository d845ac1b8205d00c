#include "core/trajectory_io.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace fmc {
namespace {

std::vector<std::string> split(const std::string& line, char separator) {
  std::vector<std::string> out;
  if (separator == ' ') {
    std::istringstream in(line);
    std::string token;
    while (in >> token) out.push_back(token);
    return out;
  }
  std::string token;
  std::istringstream in(line);
  while (std::getline(in, token, separator)) {
    const auto begin = token.find_first_not_of(" \t\r");
    const auto end = token.find_last_not_of(" \t\r");
    out.push_back(begin == std::string::npos ? "" : token.substr(begin, end - begin + 1));
  }
  return out;
}

bool is_blank_or_comment(const std::string& line) {
  const auto first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

[[noreturn]] void fail_line(const std::string& path, int line, const std::string& message) {
  throw InputError(path + ":" + std::to_string(line) + ": " + message);
}

double parse_number(const std::string& path, int line, const std::string& token, const char* what) {
  char* end = nullptr;
  const double value = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size()) {
    fail_line(path, line, std::string("expected a number for ") + what + ", got '" + token + "'");
  }
  if (!std::isfinite(value)) fail_line(path, line, std::string("non-finite value for ") + what);
  return value;
}

std::ifstream open_or_throw(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  return in;
}

void check_increasing(const std::string& path, int line, const Trajectory& trajectory, TimeNs t) {
  // Repeated stamps occur in real logs (EuRoC V1_02 estimates) and are kept;
  // a stamp that goes back is an error.
  if (!trajectory.empty() && t < trajectory.back().t) {
    fail_line(path, line,
              "timestamp " + format_seconds(t) + " s is before the previous one (" +
                  format_seconds(trajectory.back().t) + " s); stamps must not decrease");
  }
}

Pose make_pose(const std::string& path, int line, const double* xyz, double qw, double qx,
               double qy, double qz) {
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  const double norm = q.norm();
  if (norm < 0.5 || norm > 1.5) {
    fail_line(path, line, "quaternion norm " + std::to_string(norm) + " is far from 1");
  }
  return Pose(Eigen::Vector3d(xyz[0], xyz[1], xyz[2]), q.normalized());
}

}  // namespace

bool file_exists(const std::string& path) { return std::ifstream(path).good(); }

Trajectory read_tum(const std::string& path) {
  std::ifstream in = open_or_throw(path);
  Trajectory trajectory;
  std::string text;
  static const char* const kNames[] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  for (int line = 1; std::getline(in, text); ++line) {
    if (is_blank_or_comment(text)) continue;
    const auto tokens = split(text, ' ');
    if (tokens.size() != 8) {
      fail_line(path, line,
                "expected 8 values 't x y z qx qy qz qw', got " + std::to_string(tokens.size()));
    }
    const auto t = parse_seconds(tokens[0]);
    if (!t) fail_line(path, line, "expected a timestamp in seconds, got '" + tokens[0] + "'");
    double v[7];
    for (int i = 0; i < 7; ++i) v[i] = parse_number(path, line, tokens[i + 1], kNames[i + 1]);
    check_increasing(path, line, trajectory, *t);
    trajectory.push_back({*t, make_pose(path, line, v, v[6], v[3], v[4], v[5])});
  }
  return trajectory;
}

Trajectory read_euroc_csv(const std::string& path) {
  std::ifstream in = open_or_throw(path);
  Trajectory trajectory;
  std::string text;
  static const char* const kNames[] = {"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
  for (int line = 1; std::getline(in, text); ++line) {
    if (is_blank_or_comment(text)) continue;
    const auto tokens = split(text, ',');
    if (tokens.size() < 8) {
      fail_line(path, line,
                "expected at least 8 columns 't[ns], x, y, z, qw, qx, qy, qz', got " +
                    std::to_string(tokens.size()));
    }
    const auto t = parse_nanoseconds(tokens[0]);
    if (!t)
      fail_line(path, line,
                "expected an integer timestamp in nanoseconds, got '" + tokens[0] + "'");
    double v[7];
    for (int i = 0; i < 7; ++i) v[i] = parse_number(path, line, tokens[i + 1], kNames[i + 1]);
    check_increasing(path, line, trajectory, *t);
    trajectory.push_back({*t, make_pose(path, line, v, v[3], v[4], v[5], v[6])});
  }
  return trajectory;
}

Trajectory read_trajectory(const std::string& path) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0)
    return read_euroc_csv(path);
  std::ifstream in = open_or_throw(path);
  std::string text;
  while (std::getline(in, text)) {
    if (is_blank_or_comment(text)) continue;
    return text.find(',') != std::string::npos ? read_euroc_csv(path) : read_tum(path);
  }
  return {};
}

TumWriter::TumWriter(const std::string& path) : path_(path), file_(std::fopen(path.c_str(), "w")) {
  if (!file_) throw InputError(path + ": cannot open for writing");
}

void TumWriter::write(TimeNs t, const Pose& pose) {
  const Eigen::Quaterniond q = pose.q.normalized();
  std::fprintf(file_.get(), "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", format_seconds(t).c_str(),
               pose.p.x(), pose.p.y(), pose.p.z(), q.x(), q.y(), q.z(), q.w());
  std::fflush(file_.get());
}

void TumWriter::write(const Trajectory& trajectory) {
  for (const auto& s : trajectory) {
    const Eigen::Quaterniond q = s.pose.q.normalized();
    std::fprintf(file_.get(), "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                 format_seconds(s.t).c_str(), s.pose.p.x(), s.pose.p.y(), s.pose.p.z(), q.x(),
                 q.y(), q.z(), q.w());
  }
  std::fflush(file_.get());
}

void write_tum(const std::string& path, const Trajectory& trajectory) {
  TumWriter(path).write(trajectory);
}

CovarianceTable read_covariance_sidecar(const std::string& path) {
  std::ifstream in = open_or_throw(path);
  CovarianceTable table;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    if (is_blank_or_comment(text)) continue;
    const auto tokens = split(text, ' ');
    if (tokens.size() != 7 && tokens.size() != 37) {
      fail_line(path, line,
                "expected 't' and 6 (diagonal) or 36 (full) covariance values, got " +
                    std::to_string(tokens.size() - 1));
    }
    const auto t = parse_seconds(tokens[0]);
    if (!t) fail_line(path, line, "expected a timestamp in seconds, got '" + tokens[0] + "'");
    Matrix6d cov = Matrix6d::Zero();
    if (tokens.size() == 7) {
      for (int i = 0; i < 6; ++i) cov(i, i) = parse_number(path, line, tokens[i + 1], "a variance");
    } else {
      for (int i = 0; i < 36; ++i)
        cov(i / 6, i % 6) = parse_number(path, line, tokens[i + 1], "a covariance");
    }
    if ((cov - cov.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + cov.cwiseAbs().maxCoeff())) {
      fail_line(path, line, "covariance is not symmetric");
    }
    if (cov.ldlt().info() != Eigen::Success || (cov.ldlt().vectorD().array() <= 0.0).any()) {
      fail_line(path, line, "covariance is not positive definite");
    }
    if (!table.emplace(*t, cov).second) fail_line(path, line, "duplicate timestamp " + tokens[0]);
  }
  return table;
}

void write_covariance_sidecar(const std::string& path, const std::vector<TimeNs>& stamps,
                              const std::vector<Matrix6d>& covariances) {
  std::ofstream out(path);
  if (!out) throw InputError(path + ": cannot open for writing");
  out << "# t var_x var_y var_z var_rx var_ry var_rz  (or 36 values, row-major)\n";
  char buffer[64];
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    out << format_seconds(stamps[i]);
    const Matrix6d& c = covariances[i];
    const bool diagonal = (c - Matrix6d(c.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
    for (int r = 0; r < 6; ++r) {
      for (int col = 0; col < 6; ++col) {
        if (diagonal && r != col) continue;
        std::snprintf(buffer, sizeof(buffer), " %.12g", c(r, col));
        out << buffer;
      }
    }
    out << "\n";
  }
}

}  // namespace fmc
