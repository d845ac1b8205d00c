// Sensor calibration in Kalibr's own formats: the camchain YAML (cam0, cam1,
// ... with intrinsics, distortion, T_cam_imu, T_cn_cnm1) and the IMU YAML
// (noise densities and random walks in continuous-time units).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/pose.hpp"

namespace fmc {

enum class DistortionModel { kNone, kRadtan, kEquidistant };

struct CameraCalibration {
  std::string name;            // "cam0"
  std::string camera_model;    // "pinhole" (the only one supported)
  Eigen::Vector4d intrinsics;  // fx, fy, cx, cy [px]
  DistortionModel distortion = DistortionModel::kNone;
  Eigen::Vector4d distortion_coeffs = Eigen::Vector4d::Zero();  // radtan k1 k2 p1 p2 | equi k1..k4
  Pose T_cam_imu;  // maps IMU-frame points into the camera frame
  bool has_T_cn_cnm1 = false;
  Pose T_cn_cnm1;  // this camera from the previous one (Kalibr)
  int width = 0;
  int height = 0;
  double timeshift_cam_imu_s = 0.0;  // t_imu = t_cam + timeshift
  std::string rostopic;
};

struct CameraChain {
  std::vector<CameraCalibration> cameras;
};

struct ImuCalibration {
  double accelerometer_noise_density = 0.0;  // m/s^2/sqrt(Hz)
  double accelerometer_random_walk = 0.0;    // m/s^3/sqrt(Hz)
  double gyroscope_noise_density = 0.0;      // rad/s/sqrt(Hz)
  double gyroscope_random_walk = 0.0;        // rad/s^2/sqrt(Hz)
  double update_rate_hz = 0.0;
  std::string rostopic;
  double time_offset_s = 0.0;
};

const char* to_string(DistortionModel model);

// Reads a Kalibr camchain. T_cam_imu of cam_n may be omitted when T_cn_cnm1 is
// given; it is then chained from the previous camera.
CameraChain read_camchain(const ConfigNode& root);
CameraChain read_camchain_file(const std::string& path);

// Reads a Kalibr IMU YAML, flat or under an "imu0" key.
ImuCalibration read_imu_calibration(const ConfigNode& root);
ImuCalibration read_imu_calibration_file(const std::string& path);

// A 4x4 homogeneous transform; fails unless the rotation is orthonormal and
// the last row is [0 0 0 1].
Pose read_transform(const ConfigNode& node);
// The same checks on a matrix read otherwise; failures name `node`.
Pose rigid_transform(const Eigen::Matrix4d& T, const ConfigNode& node);

}  // namespace fmc

namespace fmc {

// Writers in Kalibr's formats (17 significant digits), read back exactly by
// read_camchain_file / read_imu_calibration_file.
void write_camchain_file(const std::string& path, const CameraChain& chain);
void write_imu_calibration_file(const std::string& path, const ImuCalibration& imu);

}  // namespace fmc
