// SVIO's stationary initialisation (paper Sec. 3.2.2): while the drone sits on
// the take-off point, the mean angular rate is the gyroscope bias and the mean
// specific force points along gravity, which gives the gravity-aligned initial
// reference frame IR (z up, origin at the IMU, yaw of the IMU's z axis zero).
//
// Stillness is judged from what rest looks like on a real drone with its
// rotors turning, not from the readings' spread (rotor vibration puts the
// spread at 5-40x the white noise, EuRoC V1_01): over the last window_s
//  - the images: the tracks of the left camera move less than
//    max_track_motion_px (median over the tracks seen through the window);
//  - the IMU's means, vibration averaged out over segments of segment_s: the
//    mean specific force is g within gravity_tolerance, the mean rate is under
//    max_rate (above any MEMS gyro's bias), and no segment's means stray from
//    the window's by more than the segment tolerances (an acceleration or a
//    turn shows there even when the window's mean looks like rest).
// Without image evidence (no frames given, or fewer than min_tracks tracks
// through the window: a dark or blank view) the IMU's means decide alone.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <map>
#include <optional>
#include <string>

#include "core/calibration.hpp"
#include "core/config.hpp"
#include "core/imu_sample.hpp"

namespace fmc {

struct StationaryInitSettings {
  double window_s = 1.0;
  double gravity = 9.81;
  double gravity_tolerance = 0.5;  // | |mean specific force| - g |, m/s^2
  double max_rate = 0.2;           // |mean angular rate|, rad/s
  double segment_s = 0.25;
  // A segment's mean off the window's: 0.05 rad/s over 0.25 s turns the view
  // by 0.7 deg; 0.3 m/s^2 changes the speed by 0.075 m/s.
  double segment_rate_tolerance = 0.05;  // rad/s
  double segment_accel_tolerance = 0.3;  // m/s^2
  // The view's displacement over the window (the median over the tracks): it
  // catches a slow drift the IMU cannot see. Rocking on the landing gear as
  // the rotors spin up moves it up to 1.0 px (EuRoC V1_01); 2 px at a 460 px
  // focal length is 0.25 deg of turn, or 2 cm of travel at 5 m
  // (experiments/real_data/README.md).
  double max_track_motion_px = 2.0;
  int min_tracks = 20;  // tracks through the window for image evidence
};

// Reads the `svio.initialization` section.
StationaryInitSettings read_stationary_init_settings(const ConfigNode& node);

struct StationaryInit {
  TimeNs t = 0;  // the last sample of the still window
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_IR_imu = Eigen::Quaterniond::Identity();  // IMU attitude in IR
  Eigen::Vector3d mean_specific_force = Eigen::Vector3d::Zero();
  int samples = 0;
  // The image evidence: tracks through the window (0: the IMU decided alone)
  // and their median displacement, pixels.
  int tracks = 0;
  double track_motion_px = 0.0;
};

// IR's attitude of the IMU given the up direction in the IMU frame: z up,
// the yaw taken out (unobservable; IR's yaw is that of the IMU's z axis, the
// cameras' axis, at the start).
Eigen::Quaterniond ir_attitude_from_up(const Eigen::Vector3d& up_in_imu);

// One line for the log: the rest it started from and what it found.
std::string describe(const StationaryInit& init);

class StationaryInitializer {
 public:
  explicit StationaryInitializer(const StationaryInitSettings& settings);
  // Adds a frame's left-camera tracks (id -> pixel) at IMU time t.
  void add_frame(TimeNs t, const std::map<long, Eigen::Vector2d>& left_tracks);
  // Adds a sample; returns the initialisation once the last window_s were still.
  std::optional<StationaryInit> add(const ImuSample& sample);
  // Whether the window is full but shows motion, and what showed it.
  bool moving() const { return !why_moving_.empty(); }
  const std::string& why_moving() const { return why_moving_; }

 private:
  struct ImageEvidence {
    int tracks = 0;
    double motion_px = 0.0;
  };
  std::optional<ImageEvidence> image_evidence(TimeNs from, TimeNs to) const;
  std::string imu_motion() const;

  StationaryInitSettings settings_;
  std::deque<ImuSample> window_;
  std::deque<std::pair<TimeNs, std::map<long, Eigen::Vector2d>>> frames_;
  std::string why_moving_;
};

}  // namespace fmc
