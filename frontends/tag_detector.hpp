// AprilTag detection with libapriltag (tag36h11), one detector per instance
// (libapriltag detectors are not shareable across threads: make one per
// camera). Corners come in our pixel convention (pixel centres at integers;
// libapriltag's sit at +0.5) and in the order of the tag-frame corners
// (-s/2,-s/2), (s/2,-s/2), (s/2,s/2), (-s/2,s/2), tag x right, y up, z out of
// the tag towards the viewer.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "core/config.hpp"

namespace fmc {

struct TagDetectorSettings {
  std::string family = "tag36h11";
  double decimate = 2.0;  // quad_decimate (libapriltag default): quads found at half
                          // resolution, corners refined at full (1: finds smaller tags)
  double blur = 0.0;      // quad_sigma
  bool refine_edges = true;
  int threads = 1;      // libapriltag's own worker threads per detector
  int max_hamming = 1;  // detections with more corrected bits are dropped
  // qtp.min_white_black_diff: a quad candidate's white side must be this much
  // brighter (0-255) than its black side. At 30 the concrete's texture stops
  // making thousands of candidates (detection 2.5x faster, atm_benchmark), but
  // on the sunny Zigzag (first 75 s) tags in shadow or glare are lost: single-
  // camera frames 39 -> 134, FMC-SVIL 0.144 -> 0.808 m. libapriltag's 5 stays.
  int min_white_black_diff = 5;
  // Small tags detected again in their neighbourhood upsampled by this factor
  // (1: off): libapriltag's edge refinement steps by whole pixels over +-2 px,
  // coarse against a 14 px tag's 1.7 px cells; upsampled, the step and the
  // range shrink by the factor. Tags whose longest side is at least
  // `upsample_below_px` keep their first corners.
  int upsample = 1;
  double upsample_below_px = 40.0;
  // Every tag's edges fitted again with bilinear reads (frontends/
  // tag_edge_refiner.hpp): libapriltag 3.3's whole-pixel reads put small
  // tags' corners outwards. With both on, a small tag goes to the upsampled
  // crop only when its edges do not fit in the image (fitted in the crop then):
  // at 5 m the image fit is the closer (0.07-0.11 px RMS against 0.10-0.18).
  bool subpixel_edges = false;
};

TagDetectorSettings read_tag_detector_settings(const ConfigNode& node);

struct TagDetection {
  int id = -1;
  int hamming = 0;
  double decision_margin = 0.0;
  std::array<Eigen::Vector2d, 4> corners;  // pixels, tag-frame corner order above
};

class TagDetector {
 public:
  explicit TagDetector(const TagDetectorSettings& settings);
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  // Detections in a mono8 image.
  std::vector<TagDetection> detect(const cv::Mat& mono8) const;
  // Detections inside `regions` of the image only (grown to a 16-pixel grid):
  // the image outside them is made flat, where libapriltag looks for nothing.
  std::vector<TagDetection> detect(const cv::Mat& mono8, std::vector<cv::Rect> regions) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmc
