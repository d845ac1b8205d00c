// A camera's view of a tag for the photometric factor's tests: the pixels of
// a normalized grid (spacing `step`, +-0.1) whose rays meet the tag within
// +-0.09 m of its centre, each with a footprint of one grid step and the
// brightness the model predicts (black + contrast * the box-filtered pattern).
#pragma once

#include <cmath>
#include <vector>

#include "core/pose.hpp"
#include "core/tag_pattern.hpp"
#include "factors/tag_photometric_factor.hpp"

namespace fmc::test {

inline std::vector<TagPixelSample> rendered_tag_pixels(const Pose& T_tag_cam,
                                                       const TagPattern& pattern, double tag_size_m,
                                                       double black, double contrast, double step) {
  std::vector<TagPixelSample> pixels;
  for (double ny = -0.1; ny <= 0.1; ny += step) {
    for (double nx = -0.1; nx <= 0.1; nx += step) {
      TagPixelSample p;
      p.ray_cam = Eigen::Vector3d(nx, ny, 1.0);
      const Eigen::Vector3d d = T_tag_cam.q * p.ray_cam;
      const double t = -T_tag_cam.p.z() / d.z();
      const Eigen::Vector3d x = T_tag_cam.p + t * d;
      if (std::abs(x.x()) > 0.09 || std::abs(x.y()) > 0.09) continue;
      p.half_footprint_x_m = p.half_footprint_y_m = 0.5 * t * step;
      p.intensity_dn = black + contrast * pattern.box_filtered(x.x(), x.y(), p.half_footprint_x_m,
                                                               p.half_footprint_y_m, tag_size_m);
      pixels.push_back(p);
    }
  }
  return pixels;
}

}  // namespace fmc::test
