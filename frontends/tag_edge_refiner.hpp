// Sub-pixel refinement of a detected tag's black square. Debian's libapriltag
// 3.3 refines each edge by reading whole pixels along its normal, which puts
// the corners of small tags 0.1-0.15 px outwards (upstream fixed it later with
// bilinear reads, AprilRobotics/apriltag#346). Here each edge is fitted again:
// along it, the intensity profile across the edge is read with bilinear
// interpolation, the edge point is the centroid of its black-to-white gradient
// (re-centred until it settles), a line is fitted through the points, and the
// corners become the intersections of adjacent lines. Without the tag's
// pattern the window is half a cell wide (a white data cell one cell inside
// would pull the edge outwards). With it, where the data cell beside the
// border is black the black runs two cells deep and the window widens; where
// it is white the border is a one-cell stripe, whose dip is symmetric about
// its centre at any blur, and the edge is half the stripe's width (from the
// quad's homography) outwards of that centre; beside a data cell's edge no
// point is taken.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>

#include "core/tag_pattern.hpp"

namespace fmc {

struct TagEdgeRefinerSettings {
  int cells = 8;                   // the black square spans this many cells (tag36h11: 8)
  double step_px = 0.5;            // spacing of the edge points along an edge
  double window_cells = 0.5;       // half-width of the profile window, in cells ...
  double deep_window_cells = 0.8;  // ... where the black runs two cells deep ...
  double min_window_px = 1.0;      // ... at least this many pixels (a narrower window
                                   // locks onto the pixel grid) ...
  double max_window_px = 2.0;      // ... at most this many
  // Half-width of the window about a one-cell stripe's centre, in cells: it
  // holds both of the stripe's edges; wider, the next data cell leaks in.
  double stripe_window_cells = 0.6;
  double max_shift_cells = 0.5;  // a corner moving farther keeps its first place
};

// `corners` (pixels, centres at integers, in the tag-frame order (-,-), (+,-),
// (+,+), (-,+)) refined in place in `mono8`; false (corners untouched) when an
// edge gives too few points or a corner would move too far. `pattern`: the
// tag's printed cells (optional, see above).
bool refine_tag_edges(const cv::Mat& mono8, std::array<Eigen::Vector2d, 4>* corners,
                      const TagPattern* pattern = nullptr,
                      const TagEdgeRefinerSettings& settings = {});

}  // namespace fmc
