// What the SVIO frontend gives the backend per stereo frame: each tracked
// feature's pixels and undistorted coordinates in the left and right images,
// and the frame's keyframe verdict with the frontend's account of it.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/time.hpp"

namespace fmc {

struct TrackedFeature {
  long id = 0;
  int track_length = 1;  // frames this feature has been tracked (in its stream)
  std::optional<Eigen::Vector2d> left, right;                        // pixels
  std::optional<Eigen::Vector2d> left_normalized, right_normalized;  // undistorted
  // Unitless square-root information of each point's position in its image
  // (identity: isotropic pixel noise; see KltTrackerSettings::edge_noise_ratio).
  Eigen::Matrix2d left_noise_shape = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d right_noise_shape = Eigen::Matrix2d::Identity();
};

struct FrameFeatures {
  TimeNs t = 0;
  std::vector<TrackedFeature> features;
  bool keyframe = false;
  double parallax_px = 0.0;  // since the last keyframe (left stream), keyframe.parallax statistic
  double track_ratio = 1.0;  // of the last keyframe's features still tracked
  int stereo_matches = 0;    // features seen in both images
  // Where the left stream's features went this frame (diagnostics).
  int lost_in_tracking = 0;  // KLT failed or left the image
  int lost_to_ransac = 0;    // outliers of the fundamental-matrix test
  int new_features = 0;      // detected to replenish the grid
};

}  // namespace fmc
