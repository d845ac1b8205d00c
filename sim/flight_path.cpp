#include "sim/flight_path.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/so3.hpp"

namespace fmc {

double minimum_snap_law(double tau, int order) {
  const double t = std::clamp(tau, 0.0, 1.0);
  const double t2 = t * t, t3 = t2 * t, t4 = t3 * t;
  switch (order) {
    case 0:
      return t4 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3);
    case 1:
      return t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3);
    case 2:
      return t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3);
    case 3:
      return t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3);
    default:
      return 0.0;
  }
}

FlightPath::FlightPath(std::vector<PathSegment> segments, const Pose& T_world_takeoff,
                       const FlightDynamics& dynamics)
    : dynamics_(dynamics) {
  const Eigen::Matrix3d R = T_world_takeoff.q.toRotationMatrix();
  if (std::abs(R(2, 2) - 1.0) > 1e-9)
    throw Error("flight: the take-off pose must be level (a rotation about z only)");
  if (!(dynamics.cruise_speed_mps > 0.0)) throw Error("flight: cruise speed must be positive");
  if (!(dynamics.yaw_rate_dps > 0.0)) throw Error("flight: yaw rate must be positive");
  R_world_takeoff_ = R;
  p_world_takeoff_ = T_world_takeoff.p;
  yaw_takeoff_ = std::atan2(R(1, 0), R(0, 0));
  // The last leg that flies back; after it the drone is home and, with
  // land_facing_takeoff, turns to its take-off heading (the bundle in front).
  std::size_t last_back_leg = segments.size();
  for (std::size_t i = 0; i < segments.size(); ++i)
    if (segments[i].end.x() - segments[i].start.x() < -1.0) last_back_leg = i;
  double t = dynamics.still_start_s;
  double yaw = 0.0;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const PathSegment& path = segments[i];
    TimedSegment s;
    s.path = path;
    s.t0 = t;
    s.duration = std::max(dynamics.min_segment_s, path.length() / dynamics.cruise_speed_mps);
    s.yaw0 = yaw;
    const double advance = path.end.x() - path.start.x();
    if (advance > 1.0) yaw = 0.0;    // outbound: face along the bridge
    if (advance < -1.0) yaw = M_PI;  // flying back: face the way home
    if (dynamics.land_facing_takeoff && last_back_leg < segments.size() && i > last_back_leg) {
      // Home: back to the take-off heading, turning through the side that
      // faces the bridge's centre line (y = 0), i.e. towards the structure.
      yaw = path.start.y() < 0.0 ? 0.0 : 2.0 * M_PI;
    }
    s.yaw1 = yaw;
    s.yaw_duration =
        std::min(s.duration, std::max(dynamics.min_segment_s, std::abs(s.yaw1 - s.yaw0) * 180.0 /
                                                                  M_PI / dynamics.yaw_rate_dps));
    t += s.duration;
    segments_.push_back(s);
  }
  duration_s_ = t + dynamics.still_end_s;
}

KinematicState FlightPath::state(double t_s) const {
  // Position derivatives and yaw (with its rate) in the take-off frame.
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero(),
                  a = Eigen::Vector3d::Zero(), j = Eigen::Vector3d::Zero();
  double yaw = 0.0, yaw_rate = 0.0;
  if (!segments_.empty()) {
    auto it = std::upper_bound(segments_.begin(), segments_.end(), t_s,
                               [](double t, const TimedSegment& s) { return t < s.t0; });
    if (it == segments_.begin()) {
      p = segments_.front().path.start;
      yaw = segments_.front().yaw0;
    } else {
      const TimedSegment& s = *(it - 1);
      const double T = s.duration;
      const double tau = std::min(1.0, (t_s - s.t0) / T);
      const double u = minimum_snap_law(tau, 0);
      // Time derivatives of u(t) = s(tau(t)).
      const double u1 = minimum_snap_law(tau, 1) / T, u2 = minimum_snap_law(tau, 2) / (T * T),
                   u3 = minimum_snap_law(tau, 3) / (T * T * T);
      const bool moving = t_s < s.t0 + T;
      const Eigen::Vector3d c1 = s.path.derivative(u, 1), c2 = s.path.derivative(u, 2),
                            c3 = s.path.derivative(u, 3);
      p = s.path.derivative(u, 0);
      if (moving) {
        v = c1 * u1;
        a = c2 * u1 * u1 + c1 * u2;
        j = c3 * u1 * u1 * u1 + 3.0 * c2 * u1 * u2 + c1 * u3;
      }
      const double tau_yaw = std::min(1.0, (t_s - s.t0) / s.yaw_duration);
      yaw = s.yaw0 + (s.yaw1 - s.yaw0) * minimum_snap_law(tau_yaw, 0);
      if (tau_yaw < 1.0)
        yaw_rate = (s.yaw1 - s.yaw0) * minimum_snap_law(tau_yaw, 1) / s.yaw_duration;
    }
  }
  KinematicState out;
  out.t_s = t_s;
  const Eigen::Vector3d p_w = R_world_takeoff_ * p + p_world_takeoff_;
  out.v_world = R_world_takeoff_ * v;
  out.a_world = R_world_takeoff_ * a;
  const Eigen::Vector3d j_w = R_world_takeoff_ * j;
  yaw += yaw_takeoff_;

  // Attitude: z_b along the thrust f = a + g e_z, heading x_c = (cos yaw, sin yaw, 0);
  // y_b = normalize(z_b x x_c), x_b = y_b x z_b. Its time derivative follows
  // from the jerk and the yaw rate; omega = vee(R^T dR/dt).
  const Eigen::Vector3d f = out.a_world + dynamics_.gravity_mps2 * Eigen::Vector3d::UnitZ();
  const double f_norm = f.norm();
  const Eigen::Vector3d z_b = f / f_norm;
  const Eigen::Vector3d z_b_dot = (j_w - z_b * z_b.dot(j_w)) / f_norm;
  const Eigen::Vector3d x_c(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d x_c_dot = yaw_rate * Eigen::Vector3d(-std::sin(yaw), std::cos(yaw), 0.0);
  const Eigen::Vector3d y_raw = z_b.cross(x_c);
  const Eigen::Vector3d y_raw_dot = z_b_dot.cross(x_c) + z_b.cross(x_c_dot);
  const double y_norm = y_raw.norm();
  const Eigen::Vector3d y_b = y_raw / y_norm;
  const Eigen::Vector3d y_b_dot = (y_raw_dot - y_b * y_b.dot(y_raw_dot)) / y_norm;
  const Eigen::Vector3d x_b = y_b.cross(z_b);
  const Eigen::Vector3d x_b_dot = y_b_dot.cross(z_b) + y_b.cross(z_b_dot);
  Eigen::Matrix3d R, R_dot;
  R << x_b, y_b, z_b;
  R_dot << x_b_dot, y_b_dot, z_b_dot;
  const Eigen::Matrix3d Omega = R.transpose() * R_dot;
  out.omega_body = Eigen::Vector3d(Omega(2, 1), Omega(0, 2), Omega(1, 0));
  out.T_world_body = Pose(p_w, Eigen::Quaterniond(R));
  out.specific_force_body = R.transpose() * f;
  return out;
}

}  // namespace fmc
