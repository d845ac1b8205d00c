// Renders mono8 camera images of a BridgeWorld through the calibrated
// distortion model: every pixel's ray comes from its undistorted coordinate.
// Textures are procedural and band-limited by each ray's footprint; pixels on
// object edges are supersampled (4x4) and tag pixels finer (12x12), so corners and tag edges
// are sub-pixel exact (with antialias_shading, shadow borders too). Lighting: `sunny` (sun with
// hard shadows of the deck, high contrast, lens glare towards the sun) or `cloudy` (uniform
// diffuse). Sensor: exposure, gain, shot and read noise, seeded per frame.
#pragma once

#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "frontends/tag36h11_pattern.hpp"
#include "sim/bridge_world.hpp"

namespace fmc {

struct RenderSettings {
  std::string lighting = "cloudy";                                                // sunny | cloudy
  Eigen::Vector3d sun_direction = Eigen::Vector3d(-0.4, 0.5, 0.77).normalized();  // towards the sun
  double exposure = 1.0;  // scene radiance -> fraction of full scale
  double gain_dn_per_electron = 0.25;
  double read_noise_dn = 1.5;
  bool noise = true;
  int edge_samples = 4;  // per axis on edges between primitives
  int tag_samples = 4;   // per axis on tag pixels (the lab sets 12: tag edges to 1/24 px)
  double glare = 1.0;    // sunny only: strength of the lens glare (0 turns it off)
  // Anti-alias the steps of the shading inside a surface as well as the edges
  // between primitives: shadow borders are sampled for shadow over each
  // pixel's footprint, the grass/gravel border and the ambient under the deck
  // blend over it, the ground's patches lose their contrast as the footprint
  // reaches their scale, and the range ends in a haze instead of a step (each
  // a step fixed to the pixel grid otherwise: corners that do not move with
  // the camera). Off (the default) keeps every image as rendered so far
  // (pixel-centre samples put a shadow border up to half a pixel off, and
  // differently in the two cameras); turning it on redraws every simulated
  // figure (what it did to SVIO: docs/decisions/antialias_shading.md).
  bool antialias_shading = false;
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
  // The two halves of render(): the scene radiance reaching each pixel
  // (CV_32F, glare included), and the sensor (exposure, noise, 8 bits). A
  // static scene is rendered once and exposed for every frame.
  cv::Mat render_radiance(const CameraModel& camera, const Pose& T_world_cam, double t_s) const;
  cv::Mat expose(const cv::Mat& radiance, unsigned long long noise_seed) const;
  // Ground truth for tests: the distance from `origin` along `direction` to the
  // first surface of the scene (none: the ray reaches the sky, or a surface
  // so far away that render() draws sky there).
  std::optional<double> distance_along(const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& direction) const;

 private:
  struct Hit;
  // A unit ray direction and its componentwise inverse (for slab tests).
  struct Ray {
    Eigen::Vector3d direction = Eigen::Vector3d::UnitZ(), inverse = Eigen::Vector3d::Zero();
    static Ray along(const Eigen::Vector3d& d) {
      Ray ray{d};
      ray.invert();
      return ray;
    }
    void invert() {  // the inverse from the direction
      inverse = Eigen::Vector3d(1.0 / direction.x(), 1.0 / direction.y(), 1.0 / direction.z());
    }
  };
  struct FrameGeometry;
  struct Candidates;
  struct Scratch;
  struct RayTable;
  // Undistorted normalized coordinates at every integer pixel (and one beyond
  // each side) of a camera, computed once per camera model.
  std::shared_ptr<const RayTable> ray_table(const CameraModel& camera) const;
  // The nearest surface along the ray from the frame's camera centre among a
  // tile's candidate primitives and the ground.
  Hit first_hit(const FrameGeometry& frame, const Ray& ray, const Candidates& candidates) const;
  // A sun-facing surface point's radiance in sunlight and in shadow.
  struct LitSurface {
    Eigen::Vector3d point = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::UnitZ();
    double unlit = 0.0, lit = 0.0;
  };
  // `region`: kRegionLit when the hit is sunlit (a shadow border is where it
  // changes); `surface`, when given, is set for a sun-facing hit (else zero).
  double radiance(const FrameGeometry& frame, const Ray& ray, double footprint_per_m, double t_s,
                  const Candidates& candidates, int* primitive, int* region,
                  LitSurface* surface = nullptr) const;
  // The second half of radiance(): the radiance of what the ray hit.
  double shade(const FrameGeometry& frame, const Ray& ray, const Hit& hit, double footprint_per_m,
               double t_s, int* primitive, int* region, LitSurface* surface = nullptr) const;
  // Whether the ray from `point` towards the sun hits an occluder.
  bool in_shadow(const Eigen::Vector3d& point) const;
  void build_shadow_grid();
  double tag_albedo(int bundle, double x, double y) const;

  const BridgeWorld& world_;
  RenderSettings settings_;
  bool sunny_ = false;
  Eigen::Vector3d inverse_sun_;  // for the shadow rays' slab tests
  // Tag bit patterns (10 x 10 cells for tag36h11, 0 black / 1 white), per tag id.
  std::vector<TagPattern> tag_patterns_;  // by tag id
  // Quads' rotations, cached.
  std::vector<Eigen::Matrix3d> quad_rotations_;
  // Shadow grid: occluders by the cell of their projection along the sun
  // onto the ground (a ray towards the sun projects to a single point).
  // A power of two: dividing by it is exact as a multiplication (no divider).
  static constexpr double kShadowCellM = 2.0;
  Eigen::Vector2d sun_shift_;  // ground offset along the sun per metre of height
  Eigen::Vector2d grid_origin_ = Eigen::Vector2d::Zero();
  int grid_nx_ = 0, grid_ny_ = 0;
  std::vector<std::vector<int>> shadow_grid_;  // index < boxes: box, else sphere
  mutable std::mutex scratch_mutex_;
  mutable std::vector<std::unique_ptr<Scratch>> scratch_pool_;
  mutable std::mutex tables_mutex_;
  mutable std::vector<std::pair<std::vector<double>, std::shared_ptr<const RayTable>>> tables_;
};

}  // namespace fmc
