// The shapes of the paper's flights (Table 4) as analytic path segments in the
// take-off frame (x along the bridge, z up): take off, climb, the pattern,
// then up to the return height and back to the take-off point.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/config.hpp"

namespace fmc {

struct FlightPattern {
  std::string pattern = "zigzag";  // zigzag | s_shaped | traverse (along the bridge, back, land)
  double longitudinal_m = 64.0;    // along the bridge
  double lateral_m = 8.0;          // across the bridge
  double leg_m = 8.0;              // longitudinal advance per leg
  double height_m = 4.0;
  double height_amplitude_m = 0.0;  // s_shaped: legs alternate height +- this
  bool return_home = true;          // "went up to 10 m and returned to the take-off point"
  double return_height_m = 10.0;
  double exit_lateral_m = 8.0;  // leave the deck's footprint sideways before climbing
};

// One piece of path, c(u) for u in [0, 1], with derivatives in u.
struct PathSegment {
  enum class Kind { kLine, kSweep };
  Kind kind = Kind::kLine;
  // Line: start -> end. Sweep (S-shape): x and z go start -> end (z along a
  // half cosine), y = start.y cos(pi u), so y runs from start.y to -start.y.
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  Eigen::Vector3d end = Eigen::Vector3d::Zero();

  // d-th derivative of c with respect to u (d = 0..3).
  Eigen::Vector3d derivative(double u, int d) const;
  double length() const;  // arc length (numerical for sweeps)
};

// The keys of a `flight:` section that FlightPattern reads.
std::vector<std::string> flight_pattern_keys();
FlightPattern read_flight_pattern(const ConfigNode& flight);

std::vector<PathSegment> flight_segments(const FlightPattern& pattern);

// The path sampled as a polyline, `per_sweep` points per S-shape sweep.
std::vector<Eigen::Vector3d> flight_polyline(const std::vector<PathSegment>& segments,
                                             int per_sweep = 12);

}  // namespace fmc
