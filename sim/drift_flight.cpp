#include "sim/drift_flight.hpp"

#include <cmath>
#include <random>

#include "core/error.hpp"
#include "core/so3.hpp"
#include "core/tag_map.hpp"
#include "core/trajectory_io.hpp"
#include "sim/flight_pattern.hpp"

namespace fmc {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

Matrix6d diagonal(double var_p, double var_r) {
  Matrix6d c = Matrix6d::Zero();
  c.diagonal() << var_p, var_p, var_p, var_r, var_r, var_r;
  return c;
}

}  // namespace

DriftFlightConfig read_drift_flight_config(const ConfigNode& root) {
  root.expect_keys({"flight", "odometry", "fixes", "seed"});
  DriftFlightConfig c;
  const ConfigNode f = root["flight"];
  std::vector<std::string> keys = flight_pattern_keys();
  keys.insert(keys.end(), {"speed_mps", "rate_hz", "hover_s", "takeoff"});
  f.expect_keys(keys);
  c.pattern = read_flight_pattern(f);
  c.speed_mps = f.get_or("speed_mps", c.speed_mps);
  c.rate_hz = f.get_or("rate_hz", c.rate_hz);
  c.hover_s = f.get_or("hover_s", c.hover_s);
  if (const auto t = f.find("takeoff")) c.T_world_takeoff = read_xyz_quaternion(*t);
  for (const char* key : {"speed_mps", "rate_hz"}) {
    if (f.has(key) && !(f.get<double>(key) > 0.0)) f[key].fail("must be positive");
  }
  if (const auto o = root.find("odometry")) {
    o->expect_keys({"scale_error", "yaw_drift_deg_per_m", "pitch_drift_deg_per_m",
                    "position_noise_m_per_sqrt_m", "rotation_noise_deg_per_sqrt_m"});
    c.scale_error = o->get_or("scale_error", c.scale_error);
    c.yaw_drift_deg_per_m = o->get_or("yaw_drift_deg_per_m", c.yaw_drift_deg_per_m);
    c.pitch_drift_deg_per_m = o->get_or("pitch_drift_deg_per_m", c.pitch_drift_deg_per_m);
    c.position_noise_m_per_sqrt_m =
        o->get_or("position_noise_m_per_sqrt_m", c.position_noise_m_per_sqrt_m);
    c.rotation_noise_deg_per_sqrt_m =
        o->get_or("rotation_noise_deg_per_sqrt_m", c.rotation_noise_deg_per_sqrt_m);
  }
  if (const auto x = root.find("fixes")) {
    x->expect_keys({"bundles", "range_m", "rate_hz", "max_per_pass", "sigma_position_m",
                    "sigma_rotation_deg", "outlier_probability", "outlier_m"});
    if (const auto bundles = x->find("bundles")) {
      for (const auto& b : bundles->elements()) {
        const auto v = b.as_numbers(3);
        c.bundle_positions.emplace_back(v[0], v[1], v[2]);
      }
    }
    c.fix_range_m = x->get_or("range_m", c.fix_range_m);
    c.fix_rate_hz = x->get_or("rate_hz", c.fix_rate_hz);
    c.max_fixes_per_pass = x->get_or("max_per_pass", c.max_fixes_per_pass);
    c.fix_sigma_position_m = x->get_or("sigma_position_m", c.fix_sigma_position_m);
    c.fix_sigma_rotation_deg = x->get_or("sigma_rotation_deg", c.fix_sigma_rotation_deg);
    c.fix_outlier_probability = x->get_or("outlier_probability", c.fix_outlier_probability);
    c.fix_outlier_m = x->get_or("outlier_m", c.fix_outlier_m);
    if (!(c.fix_rate_hz > 0.0)) (*x)["rate_hz"].fail("must be positive");
  }
  c.seed = static_cast<unsigned long long>(root.get_or<int>("seed", 1));
  return c;
}

DriftFlight simulate_drift_flight(const DriftFlightConfig& c) {
  std::mt19937_64 rng(c.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const auto gaussian3 = [&]() { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };

  // Ground truth: constant speed along the waypoints, a slow yaw sway.
  const auto points = flight_polyline(flight_segments(c.pattern));
  std::vector<double> arc(points.size(), 0.0);
  for (std::size_t i = 1; i < points.size(); ++i)
    arc[i] = arc[i - 1] + (points[i] - points[i - 1]).norm();
  const double dt = 1.0 / c.rate_hz;
  const double flight_s = arc.back() / c.speed_mps;
  const double total_s = c.hover_s + flight_s + c.hover_s;
  DriftFlight out;
  std::size_t segment = 0;
  for (double t = 0.0; t <= total_s + 1e-9; t += dt) {
    const double s = std::clamp((t - c.hover_s) * c.speed_mps, 0.0, arc.back());
    while (segment + 2 < points.size() && arc[segment + 1] < s) ++segment;
    const double length = arc[segment + 1] - arc[segment];
    const double alpha = length > 0.0 ? (s - arc[segment]) / length : 0.0;
    const Eigen::Vector3d p_takeoff =
        points[segment] + alpha * (points[segment + 1] - points[segment]);
    const double flying = std::clamp(t - c.hover_s, 0.0, flight_s);
    const double yaw = 0.15 * std::sin(2.0 * M_PI * flying / 40.0);
    const Pose T_takeoff_body(p_takeoff,
                              Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())));
    out.ground_truth.push_back({seconds_to_ns(t), c.T_world_takeoff * T_takeoff_body});
  }
  out.T_world_IR = out.ground_truth.front().pose;

  // Odometry: integrate the true body-frame motion with scale error, drift and noise.
  Pose T_IR_body;  // identity at take-off
  out.odometry.push_back({out.ground_truth.front().t, T_IR_body});
  out.odometry_covariance.push_back(diagonal(1e-8, 1e-10));
  const double sigma_p = c.position_noise_m_per_sqrt_m;
  const double sigma_r = c.rotation_noise_deg_per_sqrt_m * kDegToRad;
  for (std::size_t k = 1; k < out.ground_truth.size(); ++k) {
    const Pose delta = out.ground_truth[k - 1].pose.inverse() * out.ground_truth[k].pose;
    const double travelled = delta.p.norm();
    const Eigen::Vector3d drift(0.0, c.pitch_drift_deg_per_m * kDegToRad * travelled,
                                c.yaw_drift_deg_per_m * kDegToRad * travelled);
    const Eigen::Vector3d p_noisy =
        (1.0 + c.scale_error) * delta.p + sigma_p * std::sqrt(travelled) * gaussian3();
    const Eigen::Quaterniond q_noisy =
        boxplus(delta.q, drift + sigma_r * std::sqrt(travelled) * gaussian3());
    T_IR_body = T_IR_body * Pose(p_noisy, q_noisy);
    out.odometry.push_back({out.ground_truth[k].t, T_IR_body});
    const double scale_part = c.scale_error * travelled;
    const double drift_part =
        (c.yaw_drift_deg_per_m + c.pitch_drift_deg_per_m) * kDegToRad * travelled;
    out.odometry_covariance.push_back(
        diagonal(sigma_p * sigma_p * travelled + scale_part * scale_part + 1e-8,
                 sigma_r * sigma_r * travelled + drift_part * drift_part + 1e-10));
  }

  // Fixes: near a bundle, at fix_rate_hz, at most max_fixes_per_pass per pass.
  const TimeNs period = seconds_to_ns(1.0 / c.fix_rate_hz);
  TimeNs last_fix = -period;
  std::vector<int> in_pass(c.bundle_positions.size(), 0);
  const double sigma_fix_r = c.fix_sigma_rotation_deg * kDegToRad;
  for (const auto& sample : out.ground_truth) {
    for (std::size_t b = 0; b < c.bundle_positions.size(); ++b) {
      const bool near = (sample.pose.p - c.bundle_positions[b]).norm() <= c.fix_range_m;
      if (!near) {
        in_pass[b] = 0;
        continue;
      }
      if (sample.t - last_fix < period || in_pass[b] >= c.max_fixes_per_pass) continue;
      last_fix = sample.t;
      ++in_pass[b];
      Eigen::Vector3d p = sample.pose.p + c.fix_sigma_position_m * gaussian3();
      if (uniform(rng) < c.fix_outlier_probability) p += c.fix_outlier_m * gaussian3().normalized();
      const Eigen::Quaterniond q = boxplus(sample.pose.q, sigma_fix_r * gaussian3());
      out.fixes.push_back({sample.t, Pose(p, q)});
      out.fix_covariance.push_back(
          diagonal(c.fix_sigma_position_m * c.fix_sigma_position_m, sigma_fix_r * sigma_fix_r));
    }
  }
  return out;
}

void write_drift_flight(const DriftFlight& flight, const std::string& directory) {
  write_tum(directory + "/gt.tum", flight.ground_truth);
  write_tum(directory + "/odom.tum", flight.odometry);
  write_tum(directory + "/atm.tum", flight.fixes);
  std::vector<TimeNs> odom_stamps, fix_stamps;
  for (const auto& s : flight.odometry) odom_stamps.push_back(s.t);
  for (const auto& s : flight.fixes) fix_stamps.push_back(s.t);
  write_covariance_sidecar(directory + "/odom.tum.cov", odom_stamps, flight.odometry_covariance);
  write_covariance_sidecar(directory + "/atm.tum.cov", fix_stamps, flight.fix_covariance);
  write_tum(directory + "/T_world_IR.tum", {{0, flight.T_world_IR}});
}

}  // namespace fmc
