#include "sim/flight_pattern.hpp"

#include <cmath>

namespace fmc {

Eigen::Vector3d PathSegment::derivative(double u, int d) const {
  const Eigen::Vector3d delta = end - start;
  if (kind == Kind::kLine) {
    if (d == 0) return start + u * delta;
    return d == 1 ? delta : Eigen::Vector3d::Zero();
  }
  // Sweep: x linear, y = y0 ((1 + b) cos(pi u) - b cos(3 pi u)) with b = 1/8
  // (flattened at the sides, still monotonic: the S-shape of Table 4 is then
  // 109.1 m against its 109.8 m), z = z0 + dz (1 - cos(pi u)) / 2.
  constexpr double kFlatten = 0.125;
  // d^k/du^k of cos(w u): w^k cos(w u + k pi / 2).
  const auto cos_derivative = [&](double w) {
    return std::pow(w, d) * std::cos(w * u + d * M_PI / 2.0);
  };
  const double c = cos_derivative(M_PI);
  Eigen::Vector3d out;
  out.x() = d == 0 ? start.x() + u * delta.x() : (d == 1 ? delta.x() : 0.0);
  out.y() = start.y() * ((1.0 + kFlatten) * c - kFlatten * cos_derivative(3.0 * M_PI));
  out.z() = (d == 0 ? start.z() + 0.5 * delta.z() : 0.0) - 0.5 * delta.z() * c;
  return out;
}

double PathSegment::length() const {
  if (kind == Kind::kLine) return (end - start).norm();
  constexpr int kSteps = 2000;  // Simpson's rule on |c'(u)|
  double sum = 0.0;
  for (int i = 0; i <= kSteps; ++i) {
    const double weight = (i == 0 || i == kSteps) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    sum += weight * derivative(static_cast<double>(i) / kSteps, 1).norm();
  }
  return sum / (3.0 * kSteps);
}

std::vector<std::string> flight_pattern_keys() {
  return {"pattern",     "longitudinal_m",  "lateral_m",
          "leg_m",       "height_m",        "height_amplitude_m",
          "return_home", "return_height_m", "exit_lateral_m"};
}

FlightPattern read_flight_pattern(const ConfigNode& f) {
  FlightPattern p;
  p.pattern = f.get_or<std::string>("pattern", p.pattern);
  if (p.pattern != "zigzag" && p.pattern != "s_shaped" && p.pattern != "traverse") {
    f["pattern"].fail("expected zigzag, s_shaped or traverse");
  }
  p.longitudinal_m = f.get_or("longitudinal_m", p.longitudinal_m);
  p.lateral_m = f.get_or("lateral_m", p.lateral_m);
  p.leg_m = f.get_or("leg_m", p.leg_m);
  p.height_m = f.get_or("height_m", p.height_m);
  p.height_amplitude_m = f.get_or("height_amplitude_m", p.height_amplitude_m);
  p.return_home = f.get_or("return_home", p.return_home);
  p.return_height_m = f.get_or("return_height_m", p.return_height_m);
  p.exit_lateral_m = f.get_or("exit_lateral_m", p.exit_lateral_m);
  for (const char* key : {"longitudinal_m", "leg_m", "height_m"}) {
    if (f.has(key) && !(f.get<double>(key) > 0.0)) f[key].fail("must be positive");
  }
  if (p.height_amplitude_m >= p.height_m)
    f["height_amplitude_m"].fail("must be below height_m (the ground is at 0)");
  return p;
}

std::vector<PathSegment> flight_segments(const FlightPattern& c) {
  std::vector<PathSegment> segments;
  Eigen::Vector3d at(0.0, 0.0, 0.0);
  const auto line_to = [&](const Eigen::Vector3d& to) {
    if ((to - at).norm() < 1e-9) return;
    segments.push_back({PathSegment::Kind::kLine, at, to});
    at = to;
  };
  const int legs = static_cast<int>(std::ceil(c.longitudinal_m / c.leg_m - 1e-9));
  const double half = 0.5 * c.lateral_m;
  line_to({0.0, 0.0, c.height_m});
  if (c.pattern == "zigzag") {
    // Lateral passes of lateral_m joined by longitudinal steps of leg_m
    // (Table 4: 64 m + 9 x 8 m = 136 m).
    for (int i = 0; i <= legs; ++i) {
      const double x = std::min(c.longitudinal_m, i * c.leg_m);
      const double from = i % 2 == 0 ? -half : half;
      line_to({x, from, c.height_m});
      line_to({x, -from, c.height_m});
    }
  } else if (c.pattern == "traverse") {
    // The field flights (Sec. 5.1): weaving across the deck's underside along
    // the spans and back (Table 7: 199-307 m), then land where it took off
    // (return_home does not apply).
    line_to({0.0, -half, c.height_m});
    double x = 0.0;
    for (const double direction : {1.0, -1.0}) {
      for (int i = 0; i < legs; ++i) {
        x = direction > 0 ? std::min(c.longitudinal_m, x + c.leg_m) : std::max(0.0, x - c.leg_m);
        const Eigen::Vector3d to(x, -at.y(), c.height_m);
        segments.push_back({PathSegment::Kind::kSweep, at, to});
        at = to;
      }
    }
    line_to({0.0, 0.0, c.height_m});
    line_to({0.0, 0.0, 0.0});
    return segments;
  } else {
    // Sweeps across the bridge while advancing leg_m, the height alternating
    // between height_m -+ height_amplitude_m (Table 4: 2-6 m).
    line_to({0.0, -half, c.height_m - c.height_amplitude_m});
    for (int i = 0; i < legs; ++i) {
      const double side = i % 2 == 0 ? -half : half;
      const double x1 = std::min(c.longitudinal_m, (i + 1) * c.leg_m);
      const double z1 = c.height_m + (i % 2 == 0 ? 1.0 : -1.0) * c.height_amplitude_m;
      const Eigen::Vector3d to(x1, -side, z1);
      segments.push_back({PathSegment::Kind::kSweep, at, to});
      at = to;
    }
  }
  if (c.return_home) {
    // Out from under the deck sideways, up to the return height, back beside
    // the bridge, down again and in under the deck to land at the take-off
    // point (which is under the first span).
    const double exit_y = at.y() >= 0.0 ? c.exit_lateral_m : -c.exit_lateral_m;
    line_to({at.x(), exit_y, at.z()});
    line_to({at.x(), exit_y, c.return_height_m});
    line_to({0.0, exit_y, c.return_height_m});
    line_to({0.0, exit_y, c.height_m});
    line_to({0.0, 0.0, c.height_m});
    line_to({0.0, 0.0, 0.0});
  }
  return segments;
}

std::vector<Eigen::Vector3d> flight_polyline(const std::vector<PathSegment>& segments,
                                             int per_sweep) {
  std::vector<Eigen::Vector3d> points;
  if (segments.empty()) return points;
  points.push_back(segments.front().start);
  for (const auto& s : segments) {
    const int steps = s.kind == PathSegment::Kind::kLine ? 1 : per_sweep;
    for (int k = 1; k <= steps; ++k)
      points.push_back(s.derivative(static_cast<double>(k) / steps, 0));
  }
  return points;
}

}  // namespace fmc
