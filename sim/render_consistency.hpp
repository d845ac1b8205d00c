// Whether rendered pixels follow the geometry: a pure rotation moves every
// pixel's content by the rotation's homography, whatever its depth, so corners
// of one view tracked into the same view turned stay at their true pixels in a
// renderer that follows the geometry, and land elsewhere where it draws steps
// fixed to the pixel grid (RenderSettings::antialias_shading).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "sim/bridge_renderer.hpp"

namespace fmc {

// Renders the view from T_world_cam and again turned by `rad` about the
// camera's y axis (noise seeds noise_seed and noise_seed + 1), takes up to 300
// Shi-Tomasi corners of the first, and tracks each (KLT at the finest level,
// 21 px window) from its true pixel in the turned view: the offsets (px) of
// where KLT ends from the true pixels, for corners on a surface and 15 px
// inside the image.
std::vector<Eigen::Vector2d> turned_view_corner_offsets(const BridgeRenderer& renderer,
                                                        const CameraModel& camera,
                                                        const Pose& T_world_cam, double t_s,
                                                        double rad, unsigned long long noise_seed);

}  // namespace fmc
