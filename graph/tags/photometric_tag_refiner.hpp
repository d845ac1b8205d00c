// Photometric refinement of a tag-based body pose (Case 4, beyond the paper):
// starting from the corner solution, every pixel on every observed tag in both
// images is fitted by the tag's printed pattern, box-filtered over the pixel's
// footprint on the tag, through an affine response per tag and camera
// (factors/tag_photometric_factor.hpp). On small tags libapriltag's corners are
// biased by a few tenths of a pixel (the neighbouring cells' edges pull the
// fitted border lines); the pattern model has no such bias, and it uses
// hundreds of pixels per tag instead of four corners.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/calibration.hpp"
#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"
#include "core/tag_pattern.hpp"
#include "factors/registries.hpp"
#include "factors/tag_photometric_factor.hpp"
#include "frontends/tag_pose.hpp"

namespace fmc {

struct PhotometricTagSettings {
  bool enabled = true;
  int max_pixels_per_tag = 250;  // per tag and camera; larger tags are sampled on a grid
  double sigma_dn = 2.0;         // pixel noise for whitening (covariance is rescaled a posteriori)
  double huber_dn = 8.0;         // robust loss threshold, digital numbers
  int max_iterations = 15;
  // The refinement may move the corner solution by at most the larger of
  // these and max_correction_sigmas of the corner solution's own sigma (when
  // given); a larger move is rejected (a wrong basin, not a correction).
  double max_correction_m = 0.05;
  double max_correction_rad = 0.05;
  double max_correction_sigmas = 4.0;
  // The factor type of each tag's pixels in one camera (`atm.photometric.factor`,
  // from the registry): it ties the body's world pose and the tag's response
  // and takes a TagPhotometricPatchMeasurement, as tag_photometric_patch
  // (the default) does.
  std::shared_ptr<const FactorType> pixel_factor = std::make_shared<TagPhotometricPatchFactor>();
};

// Whether `type` can be the refiner's factor: it ties a pose and a
// tag_response and takes a variable-size (tag_photometric_patch) measurement.
bool fits_photometric_factor(const FactorType& type);

// The registered type `node` names (`atm.photometric.factor`) as the
// refiner's factor; fails naming the line when it is unknown or does not tie
// a pose and a tag response.
std::shared_ptr<const FactorType> photometric_factor_type(const Registries& registries,
                                                          const ConfigNode& node);

struct PhotometricTagEstimate {
  Pose T_world_body;
  // Tangent [delta_p (world), delta_theta (world, left-multiplied)], m^2 / rad^2,
  // scaled by the a-posteriori variance factor of the fit.
  Matrix6d covariance = Matrix6d::Zero();
  bool has_covariance = false;
  bool converged = false;
  int pixels = 0;  // residuals used
  int tags = 0;    // tag observations (tag and camera) used
  double rms_dn = 0.0;
};

class PhotometricTagRefiner {
 public:
  PhotometricTagRefiner(const TagMap& map, const CameraChain& cameras,
                        PhotometricTagSettings settings);

  // images[c]: the mono8 image of camera c (nullptr: that camera is not used);
  // start_covariance: the corner solution's, [p; theta] (nullptr: fixed bounds).
  PhotometricTagEstimate refine(const std::vector<TagObservation>& observations,
                                const std::array<const cv::Mat*, 2>& images,
                                const Pose& T_world_body_start,
                                const Matrix6d* start_covariance = nullptr) const;
  const PhotometricTagSettings& settings() const { return settings_; }

 private:
  struct TagSamples;
  std::optional<TagSamples> sample_tag(const std::vector<TagObservation>& observations,
                                       std::size_t i, const cv::Mat* image,
                                       const Pose& T_world_body_start) const;

  TagMap map_;
  CameraChain cameras_;
  std::vector<CameraModel> models_;
  // [camera][v * width + u]: the undistorted normalized point of each pixel
  // centre (undistortion is iterative; the refinement reads thousands).
  std::vector<std::vector<Eigen::Vector2d>> pixel_rays_;
  std::vector<std::vector<std::shared_ptr<const TagPattern>>> patterns_;  // [bundle][tag]
  PhotometricTagSettings settings_;
};

}  // namespace fmc
