// A whole simulated flight from one YAML config: the bridge world, the flight
// (Table 4 patterns), the D455 stereo rig (Kalibr camchain) and IMU, written
// as an EuRoC/ASL folder with the rig's calibration and the tag map.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/calibration.hpp"
#include "core/euroc_layout.hpp"
#include "sim/bridge_renderer.hpp"
#include "sim/bridge_world.hpp"
#include "sim/flight_path.hpp"
#include "sim/imu_simulator.hpp"

namespace fmc {

struct SimulationConfig {
  BridgeWorldConfig world;
  FlightPattern pattern;
  FlightDynamics dynamics;
  double takeoff_yaw_rad = 0.0;
  CameraChain cameras;
  double camera_rate_hz = 30.0;
  ImuCalibration imu_calibration;
  ImuSimulationConfig imu;
  RenderSettings render;
  unsigned long long seed = 1;
  // Written stamps are epoch + flight time (ROS bags cannot hold t = 0).
  TimeNs epoch_ns = 1'700'000'000'000'000'000LL;
};

// The flight body frame is x forward, y left, z up; the D455's IMU (and its
// cameras) look along body x with x right and y down.
Eigen::Matrix3d d455_R_body_imu();

// Reads a simulator config; camchain and imu files resolve relative to it.
SimulationConfig read_simulation_config(const ConfigNode& root);

struct SimulationSummary {
  double duration_s = 0.0;
  double path_length_m = 0.0;
  std::size_t imu_samples = 0;
  std::size_t stereo_frames = 0;
  double render_seconds = 0.0;
};

using SimulationProgress = std::function<void(std::size_t frame, std::size_t frames)>;

// One simulated flight, everything but the images computed up front: the
// world, the path, the IMU samples and the ground truth (the IMU frame's state)
// with stamps epoch + flight time. Frames are rendered on demand, the two
// cameras in parallel; frame f is the same image however it is asked for.
class SimulatedFlight {
 public:
  // `duration_s` <= 0 simulates the whole flight.
  SimulatedFlight(SimulationConfig config, double duration_s);
  SimulatedFlight(const SimulatedFlight&) = delete;  // the renderer refers to world_
  SimulatedFlight& operator=(const SimulatedFlight&) = delete;

  const SimulationConfig& config() const { return config_; }
  const BridgeWorld& world() const { return world_; }
  const FlightPath& path() const { return path_; }
  double duration_s() const { return end_s_; }
  double path_length_m() const { return path_length_m_; }  // flown up to duration_s()
  const std::vector<ImuSample>& imu() const { return imu_; }
  const std::vector<GroundTruthState>& ground_truth() const { return states_; }
  std::size_t frames() const { return frames_; }
  TimeNs frame_stamp(std::size_t f) const;  // epoch + f / rate
  // Image stamp t_cam shows the scene at IMU time t_cam + timeshift_cam_imu
  // (Kalibr's convention).
  cv::Mat render(std::size_t f, int camera) const;
  // T_world_cam of a camera at frame f (the pose render() draws from).
  Pose camera_pose(std::size_t f, int camera) const;
  std::pair<cv::Mat, cv::Mat> render_stereo(std::size_t f) const;

 private:
  SimulationConfig config_;
  BridgeWorld world_;
  FlightPath path_;
  double end_s_ = 0.0, path_length_m_ = 0.0;
  std::vector<ImuSample> imu_;
  std::vector<GroundTruthState> states_;
  std::size_t frames_ = 0;
  std::unique_ptr<BridgeRenderer> renderer_;
  std::vector<CameraModel> models_;
};

// Writes DIR/mav0/{cam0,cam1,imu0,state_groundtruth_estimate0}, DIR/camchain.yaml,
// DIR/imu.yaml and DIR/tag_map.yaml. `duration_s` <= 0 simulates the whole
// flight; `images` false skips rendering (IMU and ground truth only).
// The same flight can also go into a ROS1 bag (`ros1_bag`, a .bag path) and
// a ROS 2 bag (`ros2_directory`, a rosbag2 directory of `ros2_storage` mcap
// or sqlite3): /cam0/image_raw, /cam1/image_raw (sensor_msgs Image mono8),
// /imu0 (Imu) and /groundtruth (geometry_msgs PoseStamped, the IMU frame's
// pose, at 100 Hz).
struct SimulationBags {
  std::string ros1_bag;
  std::string ros2_directory, ros2_storage = "mcap";
};
SimulationSummary write_simulated_flight(const SimulationConfig& config,
                                         const std::string& directory, double duration_s,
                                         bool images, const SimulationProgress& progress = {},
                                         const SimulationBags& bags = {});

}  // namespace fmc
