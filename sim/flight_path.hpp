// A flight along analytic path segments with smooth timing and a quadrotor's
// attitude, evaluated in closed form with its derivatives, so IMU readings
// come from the trajectory's analytic derivatives and not from differences of
// sampled poses.
//
// Each segment is traversed with a 7th-order (minimum-snap) time law that
// starts and ends at rest with zero acceleration and jerk, so position is C3
// and angular velocity is continuous across segments. The body (= IMU) frame
// is x forward, y left, z up; its z axis follows the thrust direction
// a + g e_z (a multicopter tilts to accelerate) and its yaw follows a policy:
// face along the bridge (+x of the take-off frame) outbound, turn to face -x
// on legs that fly back, and back to the take-off heading once home
// (land_facing_takeoff). A turn is made at the start of its leg (as PX4's
// mission mode heads for the next waypoint), on its own minimum-snap law at a
// mean rate of yaw_rate_dps, so the camera looks where the drone flies.
#pragma once

#include <vector>

#include "core/pose.hpp"
#include "sim/flight_pattern.hpp"

namespace fmc {

struct FlightDynamics {
  double cruise_speed_mps = 0.8;  // mean speed over a segment (peak = 2.19x)
  double min_segment_s = 2.0;
  double still_start_s = 3.0;  // at rest on the ground before take-off (IMU initialisation)
  double still_end_s = 2.0;
  double yaw_rate_dps = 20.0;  // mean yaw rate of a turn (peak = 2.19x)
  // After the last leg that flies back, turn to the take-off heading so the
  // landing sees the bundle in front of the take-off point, as the take-off did.
  bool land_facing_takeoff = true;
  double gravity_mps2 = 9.81;
};

struct KinematicState {
  double t_s = 0.0;
  Pose T_world_body;
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_world = Eigen::Vector3d::Zero();     // kinematic acceleration
  Eigen::Vector3d omega_body = Eigen::Vector3d::Zero();  // angular velocity, body frame
  Eigen::Vector3d specific_force_body =
      Eigen::Vector3d::Zero();  // R^T (a + g e_z): what an accelerometer reads
};

class FlightPath {
 public:
  // `T_world_takeoff` must be level (its rotation a yaw); the segments are in
  // the take-off frame.
  FlightPath(std::vector<PathSegment> segments, const Pose& T_world_takeoff,
             const FlightDynamics& dynamics);

  double duration_s() const { return duration_s_; }
  KinematicState state(double t_s) const;

 private:
  struct TimedSegment {
    PathSegment path;
    double t0 = 0.0;
    double duration = 0.0;
    double yaw0 = 0.0;
    double yaw1 = 0.0;
    double yaw_duration = 0.0;  // the turn from yaw0 to yaw1, from t0
  };
  std::vector<TimedSegment> segments_;
  Eigen::Matrix3d R_world_takeoff_;
  Eigen::Vector3d p_world_takeoff_;
  double yaw_takeoff_ = 0.0;
  FlightDynamics dynamics_;
  double duration_s_ = 0.0;
};

// The 7th-order rest-to-rest time law s(tau) on [0, 1] and its derivatives in
// tau (order 0..3): s = 35 t^4 - 84 t^5 + 70 t^6 - 20 t^7.
double minimum_snap_law(double tau, int order);

}  // namespace fmc
