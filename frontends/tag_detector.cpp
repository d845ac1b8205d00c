#include "frontends/tag_detector.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/error.hpp"
#include "frontends/tag36h11_pattern.hpp"
#include "frontends/tag_edge_refiner.hpp"

namespace fmc {
namespace {

constexpr int kCornerOrder[4] = {0, 1, 2, 3};  // ours[k] = libapriltag's p[kCornerOrder[k]]

}  // namespace

TagDetectorSettings read_tag_detector_settings(const ConfigNode& n) {
  n.expect_keys({"family", "decimate", "blur", "refine_edges", "threads", "max_hamming",
                 "min_white_black_diff", "upsample", "upsample_below_px", "subpixel_edges"});
  TagDetectorSettings s;
  s.family = n.get_or<std::string>("family", s.family);
  if (s.family != "tag36h11") n["family"].fail("only tag36h11 is supported");
  s.decimate = n.get_or("decimate", s.decimate);
  if (!(s.decimate >= 1.0)) n["decimate"].fail("must be 1 or more");
  s.blur = n.get_or("blur", s.blur);
  if (s.blur < 0.0) n["blur"].fail("must be zero or positive");
  s.refine_edges = n.get_or("refine_edges", s.refine_edges);
  s.threads = n.get_or("threads", s.threads);
  if (s.threads < 1) n["threads"].fail("must be at least 1");
  s.max_hamming = n.get_or("max_hamming", s.max_hamming);
  if (s.max_hamming < 0 || s.max_hamming > 3) n["max_hamming"].fail("expected 0 to 3");
  s.min_white_black_diff = n.get_or("min_white_black_diff", s.min_white_black_diff);
  if (s.min_white_black_diff < 0 || s.min_white_black_diff > 255)
    n["min_white_black_diff"].fail("expected 0 to 255 (grey levels)");
  s.upsample = n.get_or("upsample", s.upsample);
  if (s.upsample < 1 || s.upsample > 8) n["upsample"].fail("expected 1 (off) to 8");
  s.upsample_below_px = n.get_or("upsample_below_px", s.upsample_below_px);
  if (!(s.upsample_below_px > 0.0)) n["upsample_below_px"].fail("must be positive (pixels)");
  s.subpixel_edges = n.get_or("subpixel_edges", s.subpixel_edges);
  return s;
}

struct TagDetector::Impl {
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  // Full resolution, one thread, for small crops; with a family of its own
  // (a detector frees its families' decode tables).
  apriltag_family_t* refiner_family = nullptr;
  apriltag_detector_t* refiner = nullptr;
  TagDetectorSettings settings;
  cv::Mat masked;  // detect(image, regions)'s scratch image

  // libapriltag's detections in an image, corners in our convention.
  std::vector<TagDetection> run(apriltag_detector_t* td, const cv::Mat& mono8) const;
  // `det` detected again in its neighbourhood upsampled; false when lost there.
  bool refine_upsampled(const cv::Mat& mono8, TagDetection* det) const;
  // Every detection's corners refined in the whole image (subpixel edges,
  // upsampled crops) as the settings ask.
  void refine(const cv::Mat& mono8, std::vector<TagDetection>* detections) const;
  // Whether `det` is under upsample_below_px (and upsampling is on).
  bool is_small(const TagDetection& det) const;
  // refine_tag_edges with the tag's pattern; false (corners kept) when the
  // edges do not fit.
  bool refine_edges_subpixel(const cv::Mat& mono8, TagDetection* det) const;
};

std::vector<TagDetection> TagDetector::Impl::run(apriltag_detector_t* td,
                                                 const cv::Mat& mono8) const {
  image_u8_t image{mono8.cols, mono8.rows, static_cast<int32_t>(mono8.step),
                   const_cast<uint8_t*>(mono8.data)};
  zarray_t* found = apriltag_detector_detect(td, &image);
  std::vector<TagDetection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(found, i, &d);
    if (d->hamming > settings.max_hamming) continue;
    TagDetection det;
    det.id = d->id;
    det.hamming = d->hamming;
    det.decision_margin = d->decision_margin;
    // libapriltag's p[0..3] come in our corner order (checked against the
    // projections of rendered tags in tests/frontends); its pixel centres sit
    // at +0.5.
    for (int k = 0; k < 4; ++k) {
      const double* p = d->p[kCornerOrder[k]];
      det.corners[static_cast<std::size_t>(k)] = Eigen::Vector2d(p[0] - 0.5, p[1] - 0.5);
    }
    out.push_back(det);
  }
  apriltag_detections_destroy(found);
  return out;
}

bool TagDetector::Impl::refine_upsampled(const cv::Mat& mono8, TagDetection* det) const {
  Eigen::Vector2d lo = det->corners[0], hi = det->corners[0];
  for (const auto& c : det->corners) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  // The white quiet zone (one cell) and room for the quad search around it.
  const double margin = std::max(4.0, 0.35 * (hi - lo).maxCoeff());
  const int x0 = std::max(0, static_cast<int>(std::floor(lo.x() - margin)));
  const int y0 = std::max(0, static_cast<int>(std::floor(lo.y() - margin)));
  const int x1 = std::min(mono8.cols, static_cast<int>(std::ceil(hi.x() + margin)) + 1);
  const int y1 = std::min(mono8.rows, static_cast<int>(std::ceil(hi.y() + margin)) + 1);
  if (x1 - x0 < 4 || y1 - y0 < 4) return false;
  const int k = settings.upsample;
  cv::Mat crop;
  cv::resize(mono8(cv::Rect(x0, y0, x1 - x0, y1 - y0)), crop, cv::Size(), k, k, cv::INTER_CUBIC);
  const Eigen::Vector2d centre =
      0.25 * (det->corners[0] + det->corners[1] + det->corners[2] + det->corners[3]);
  // cv::resize puts the crop's pixel centre c at (c + 0.5) / k - 0.5 of the source.
  const auto to_source = [&](const Eigen::Vector2d& c) {
    return Eigen::Vector2d(x0 + (c.x() + 0.5) / k - 0.5, y0 + (c.y() + 0.5) / k - 0.5);
  };
  for (TagDetection again : run(refiner, crop)) {
    if (again.id != det->id) continue;
    // Edges fitted in the crop, where the cells are k times wider.
    if (settings.subpixel_edges) refine_edges_subpixel(crop, &again);
    TagDetection mapped = again;
    Eigen::Vector2d mapped_centre = Eigen::Vector2d::Zero();
    for (auto& c : mapped.corners) {
      c = to_source(c);
      mapped_centre += 0.25 * c;
    }
    if ((mapped_centre - centre).norm() > 0.25 * (hi - lo).maxCoeff()) continue;
    *det = mapped;
    return true;
  }
  return false;
}

namespace {

// A libapriltag detector for `family` with the settings' thresholds; the
// upsampled crops get full resolution and one thread.
apriltag_detector_t* make_detector(apriltag_family_t* family, const TagDetectorSettings& settings,
                                   double decimate, int threads) {
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family_bits(td, family, settings.max_hamming);
  td->quad_decimate = static_cast<float>(decimate);
  td->quad_sigma = static_cast<float>(settings.blur);
  td->refine_edges = settings.refine_edges ? 1 : 0;
  td->nthreads = threads;
  td->qtp.min_white_black_diff = settings.min_white_black_diff;
  return td;
}

}  // namespace

TagDetector::TagDetector(const TagDetectorSettings& settings) : impl_(std::make_unique<Impl>()) {
  impl_->family = tag36h11_create();
  impl_->detector = make_detector(impl_->family, settings, settings.decimate, settings.threads);
  impl_->settings = settings;
  if (settings.upsample > 1) {
    impl_->refiner_family = tag36h11_create();
    impl_->refiner = make_detector(impl_->refiner_family, settings, 1.0, 1);
  }
}

TagDetector::~TagDetector() {
  if (impl_->refiner != nullptr) {
    apriltag_detector_destroy(impl_->refiner);
    tag36h11_destroy(impl_->refiner_family);
  }
  apriltag_detector_destroy(impl_->detector);
  tag36h11_destroy(impl_->family);
}

std::vector<TagDetection> TagDetector::detect(const cv::Mat& mono8) const {
  if (mono8.type() != CV_8UC1) throw Error("tag detection needs a mono8 image");
  std::vector<TagDetection> out = impl_->run(impl_->detector, mono8);
  impl_->refine(mono8, &out);
  return out;
}

namespace {

// libapriltag thresholds the decimated image in 4-pixel tiles: regions on a
// 16-pixel grid (decimation 1, 2 or 4) cover whole tiles.
constexpr int kRegionGrid = 16;

// `r` grown outwards to the region grid and clipped to the image.
cv::Rect aligned_in_image(const cv::Rect& r, const cv::Size& image) {
  const int g = kRegionGrid;
  const int x0 = std::max(0, r.x / g * g), y0 = std::max(0, r.y / g * g);
  const int x1 = std::min(image.width, (r.x + r.width + g - 1) / g * g);
  const int y1 = std::min(image.height, (r.y + r.height + g - 1) / g * g);
  return {x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
}

}  // namespace

std::vector<TagDetection> TagDetector::detect(const cv::Mat& mono8,
                                              std::vector<cv::Rect> regions) const {
  if (mono8.type() != CV_8UC1) throw Error("tag detection needs a mono8 image");
  // The regions in an image of the whole frame's size, the rest one grey
  // level: libapriltag leaves flat tiles out of its segmentation (their
  // contrast is under min_white_black_diff), so the cost follows the regions'
  // area, and a tag keeps its pixel coordinates. Its quad fit depends on them
  // (ties in its sort of edge points): crops moved marginal tags' corners by up
  // to 0.16 px and let them pass or fail, in place they come out as in the
  // whole frame.
  cv::Mat& masked = impl_->masked;
  masked.create(mono8.size(), CV_8UC1);
  masked.setTo(cv::Scalar(128));
  bool any = false;
  for (const cv::Rect& region : regions) {
    const cv::Rect r = aligned_in_image(region, mono8.size());
    if (r.area() == 0) continue;
    mono8(r).copyTo(masked(r));
    any = true;
  }
  if (!any) return {};
  std::vector<TagDetection> out = impl_->run(impl_->detector, masked);
  impl_->refine(mono8, &out);
  return out;
}

void TagDetector::Impl::refine(const cv::Mat& mono8, std::vector<TagDetection>* detections) const {
  for (TagDetection& det : *detections) {
    // Edges fitted in the image first; a small tag whose edges do not fit
    // there (cells under a pixel wide across an edge) is detected again
    // upsampled (and fitted there); a tag lost in its crop keeps its corners.
    if (settings.subpixel_edges && refine_edges_subpixel(mono8, &det)) continue;
    if (is_small(det)) refine_upsampled(mono8, &det);
  }
}

bool TagDetector::Impl::is_small(const TagDetection& det) const {
  if (refiner == nullptr) return false;
  double longest = 0.0;
  for (std::size_t k = 0; k < 4; ++k)
    longest = std::max(longest, (det.corners[k] - det.corners[(k + 1) % 4]).norm());
  return longest < settings.upsample_below_px;
}

bool TagDetector::Impl::refine_edges_subpixel(const cv::Mat& mono8, TagDetection* det) const {
  const TagPattern pattern = tag36h11_pattern(det->id);
  return refine_tag_edges(mono8, &det->corners, &pattern);
}

}  // namespace fmc
