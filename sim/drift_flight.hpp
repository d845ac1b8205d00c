// A flight without images: the ground-truth path of the paper's flights
// (Table 4: zigzag or S-shaped under the bridge), an odometry that drifts the
// way a VIO does (scale error, yaw/pitch drift per metre, random walk), and
// tag fixes near the pier bundles. It feeds the fusion module until the
// rendering simulator and the real SVIO/ATM exist, and stays as a fast,
// controllable test bed for fusion research (weights, horizons, outliers).
#pragma once

#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/pose.hpp"
#include "sim/flight_pattern.hpp"

namespace fmc {

struct DriftFlightConfig {
  // Flight (Table 4), flown at constant speed along its polyline.
  FlightPattern pattern;
  double speed_mps = 1.0;
  double rate_hz = 30.0;
  double hover_s = 2.0;
  Pose T_world_takeoff = Pose(Eigen::Vector3d(-3.0, 0.0, 0.0), Eigen::Quaterniond::Identity());
  // Odometry drift.
  double scale_error = 0.02;
  double yaw_drift_deg_per_m = 0.08;
  double pitch_drift_deg_per_m = 0.01;
  double position_noise_m_per_sqrt_m = 0.01;
  double rotation_noise_deg_per_sqrt_m = 0.05;
  // Tag fixes.
  std::vector<Eigen::Vector3d> bundle_positions;  // world, one per pier (and take-off)
  double fix_range_m = 5.0;                       // horizontal distance within which fixes arrive
  double fix_rate_hz = 5.0;
  int max_fixes_per_pass = 1000;
  double fix_sigma_position_m = 0.03;
  double fix_sigma_rotation_deg = 0.5;
  double fix_outlier_probability = 0.0;
  double fix_outlier_m = 2.0;
  unsigned long long seed = 1;
};

DriftFlightConfig read_drift_flight_config(const ConfigNode& root);

struct DriftFlight {
  Pose T_world_IR;                            // the true local-to-world transform (take-off pose)
  Trajectory ground_truth;                    // world frame
  Trajectory odometry;                        // IR frame, drifting
  std::vector<Matrix6d> odometry_covariance;  // of the motion since the previous pose
  Trajectory fixes;                           // world frame
  std::vector<Matrix6d> fix_covariance;
};

DriftFlight simulate_drift_flight(const DriftFlightConfig& config);

// Writes gt.tum, odom.tum (+ odom.tum.cov), atm.tum (+ atm.tum.cov) into dir.
void write_drift_flight(const DriftFlight& flight, const std::string& directory);

}  // namespace fmc
