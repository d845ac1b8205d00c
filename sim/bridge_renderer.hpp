// Renders mono8 camera images of a BridgeWorld through the calibrated
// distortion model: every pixel's ray comes from its undistorted coordinate.
// Textures are procedural and band-limited by each ray's footprint; pixels on
// object edges and on tags are supersampled (4x4), so corners and tag edges
// are sub-pixel exact. Lighting: `sunny` (sun with hard shadows of the deck,
// high contrast) or `cloudy` (uniform diffuse). Sensor: exposure, gain, shot
// and read noise, seeded per frame.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "sim/bridge_world.hpp"

namespace fmc {

struct RenderSettings {
  std::string lighting = "cloudy";                                                // sunny | cloudy
  Eigen::Vector3d sun_direction = Eigen::Vector3d(-0.4, 0.5, 0.77).normalized();  // towards the sun
  double exposure = 1.0;  // scene radiance -> fraction of full scale
  double gain_dn_per_electron = 0.25;
  double read_noise_dn = 1.5;
  bool noise = true;
  int edge_samples = 4;  // per axis on edges and tags
};

RenderSettings read_render_settings(const ConfigNode& node);

class BridgeRenderer {
 public:
  BridgeRenderer(const BridgeWorld& world, RenderSettings settings);
  ~BridgeRenderer();
  BridgeRenderer(const BridgeRenderer&) = delete;
  BridgeRenderer& operator=(const BridgeRenderer&) = delete;

  // One image of the camera at T_world_cam (z forward) at time t_s (the river
  // moves); `noise_seed` seeds its sensor noise.
  cv::Mat render(const CameraModel& camera, const Pose& T_world_cam, double t_s,
                 unsigned long long noise_seed) const;

 private:
  struct Hit;
  struct Scene;
  double radiance(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double footprint,
                  double t_s, const std::vector<int>& candidates, int* primitive) const;
  bool occluded(const Eigen::Vector3d& point, const Eigen::Vector3d& dir) const;
  double tag_albedo(int bundle, double x, double y) const;

  const BridgeWorld& world_;
  RenderSettings settings_;
  // Tag bit patterns (10 x 10 cells for tag36h11, 0 black / 1 white), per tag id.
  std::vector<std::vector<unsigned char>> tag_bits_;
  int tag_cells_ = 10;
};

}  // namespace fmc
