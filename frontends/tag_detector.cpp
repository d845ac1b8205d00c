#include "frontends/tag_detector.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include "core/error.hpp"

namespace fmc {
namespace {

constexpr int kCornerOrder[4] = {0, 1, 2, 3};  // ours[k] = libapriltag's p[kCornerOrder[k]]

}  // namespace

TagDetectorSettings read_tag_detector_settings(const ConfigNode& n) {
  n.expect_keys({"family", "decimate", "blur", "refine_edges", "threads", "max_hamming",
                 "min_white_black_diff"});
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
  return s;
}

struct TagDetector::Impl {
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  int max_hamming = 1;
};

TagDetector::TagDetector(const TagDetectorSettings& settings) : impl_(std::make_unique<Impl>()) {
  impl_->family = tag36h11_create();
  impl_->detector = apriltag_detector_create();
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, settings.max_hamming);
  impl_->detector->quad_decimate = static_cast<float>(settings.decimate);
  impl_->detector->quad_sigma = static_cast<float>(settings.blur);
  impl_->detector->refine_edges = settings.refine_edges ? 1 : 0;
  impl_->detector->nthreads = settings.threads;
  impl_->detector->qtp.min_white_black_diff = settings.min_white_black_diff;
  impl_->max_hamming = settings.max_hamming;
}

TagDetector::~TagDetector() {
  apriltag_detector_destroy(impl_->detector);
  tag36h11_destroy(impl_->family);
}

std::vector<TagDetection> TagDetector::detect(const cv::Mat& mono8) const {
  if (mono8.type() != CV_8UC1) throw Error("tag detection needs a mono8 image");
  image_u8_t image{mono8.cols, mono8.rows, static_cast<int32_t>(mono8.step),
                   const_cast<uint8_t*>(mono8.data)};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &image);
  std::vector<TagDetection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(found, i, &d);
    if (d->hamming > impl_->max_hamming) continue;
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

}  // namespace fmc
