// The records and folder layout of an EuRoC/ASL dataset, shared by the
// simulator's writer (sim/) and the dataset reader (frontends/).
#pragma once

#include <Eigen/Core>
#include <string>

#include "core/pose.hpp"

namespace fmc {

// Full ground-truth state as in state_groundtruth_estimate0/data.csv.
struct GroundTruthState {
  TimeNs t = 0;
  Pose T_world_body;
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();
};

struct ImageEntry {
  TimeNs t = 0;
  std::string filename;  // relative to the camera's data/ folder
};

// Paths inside a dataset folder (DIR/mav0/...).
struct EurocLayout {
  explicit EurocLayout(std::string root) : root_(std::move(root)) {}
  std::string imu_csv() const { return root_ + "/mav0/imu0/data.csv"; }
  std::string groundtruth_csv() const {
    return root_ + "/mav0/state_groundtruth_estimate0/data.csv";
  }
  std::string camera_csv(int index) const { return camera_dir(index) + "/data.csv"; }
  std::string camera_dir(int index) const { return root_ + "/mav0/cam" + std::to_string(index); }
  const std::string& root() const { return root_; }

 private:
  std::string root_;
};

}  // namespace fmc
