// The calibration an EuRoC/ASL folder carries itself: mav0/cam0/sensor.yaml,
// cam1/sensor.yaml and imu0/sensor.yaml, each with its sensor's pose in the
// body frame (T_BS: p_body = T_BS p_sensor), the cameras' pinhole intrinsics,
// radial-tangential or equidistant distortion, resolution and rate, and the
// IMU's noise densities, random walks and rate (Kalibr's units).
#pragma once

#include <optional>
#include <string>

#include "core/calibration.hpp"

namespace fmc {

struct EurocCalibration {
  CameraChain cameras;  // cam0, cam1 with T_cam_imu and cam1's T_cn_cnm1
  ImuCalibration imu;
  std::string source;  // the files read, for the run's account
};

// Reads DIR/mav0/{cam0,cam1,imu0}/sensor.yaml; nullopt when cam0's is absent.
// A file that is present but malformed fails with its path and the field.
std::optional<EurocCalibration> read_euroc_calibration(const std::string& dir);

}  // namespace fmc
