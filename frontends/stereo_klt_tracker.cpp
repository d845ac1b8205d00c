#include "frontends/stereo_klt_tracker.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "core/error.hpp"
#include "core/order_statistic.hpp"
#include "frontends/stereo_epipolar.hpp"

namespace fmc {

StereoKltTracker::StereoKltTracker(KltTrackerSettings settings, const CameraModel& left,
                                   const CameraModel& right, std::optional<Pose> T_right_left)
    : settings_(std::move(settings)),
      left_model_(left),
      right_model_(right),
      T_right_left_(std::move(T_right_left)) {
  if (settings_.stereo_epipolar_snap && !T_right_left_)
    throw ConfigError(
        "svio.frontend.stereo_epipolar_snap needs the rig's extrinsic (cam1 T_cn_cnm1)");
}

namespace {

cv::Size window(const KltTrackerSettings& s) { return {s.window_px, s.window_px}; }

bool inside(const cv::Point2f& p, const cv::Mat& image) {
  return p.x >= 0.0f && p.y >= 0.0f && p.x <= image.cols - 1.0f && p.y <= image.rows - 1.0f;
}

// Undistorted points in "ideal pixels" (normalized times the focal length),
// where a pixel threshold means what it says for the fundamental-matrix test.
std::vector<cv::Point2f> ideal_pixels(const std::vector<cv::Point2f>& points,
                                      const CameraModel& model) {
  std::vector<cv::Point2f> out;
  const Eigen::Vector2d f = model.to_pixel({1.0, 1.0}) - model.to_pixel({0.0, 0.0});
  for (const auto& p : points) {
    const Eigen::Vector2d n = model.undistort(model.from_pixel({p.x, p.y}));
    out.emplace_back(static_cast<float>(f.x() * n.x()), static_cast<float>(f.y() * n.y()));
  }
  return out;
}

}  // namespace

Eigen::Matrix2d klt_structure_tensor(const cv::Mat& mono8, const Eigen::Vector2d& p,
                                     int window_px) {
  const int half = window_px / 2;
  const int cu = static_cast<int>(std::lround(p.x())), cv = static_cast<int>(std::lround(p.y()));
  // G = sum over the window of grad I grad I^T (central differences).
  double xx = 0.0, xy = 0.0, yy = 0.0;
  for (int v = std::max(1, cv - half); v <= std::min(mono8.rows - 2, cv + half); ++v) {
    const unsigned char* row = mono8.ptr<unsigned char>(v);
    const unsigned char* up = mono8.ptr<unsigned char>(v - 1);
    const unsigned char* down = mono8.ptr<unsigned char>(v + 1);
    for (int u = std::max(1, cu - half); u <= std::min(mono8.cols - 2, cu + half); ++u) {
      const double gx = 0.5 * (row[u + 1] - row[u - 1]), gy = 0.5 * (down[u] - up[u]);
      xx += gx * gx;
      xy += gx * gy;
      yy += gy * gy;
    }
  }
  return (Eigen::Matrix2d() << xx, xy, xy, yy).finished();
}

double baseline_information_ratio(const Eigen::Matrix2d& G) {
  // The information on a shift along x with y free is 1 / (G^-1)_xx =
  // det G / G_yy; over the strongest eigenvalue: 1 at a corner or a vertical
  // edge, the eigenvalue ratio at a horizontal edge.
  const double strong = 0.5 * (G.trace() + std::hypot(G(0, 0) - G(1, 1), 2.0 * G(0, 1)));
  if (!(strong > 0.0) || !(G(1, 1) > 0.0)) return G(0, 0) > 0.0 ? 1.0 : 0.0;
  return std::clamp(G.determinant() / (strong * G(1, 1)), 0.0, 1.0);
}

Eigen::Matrix2d klt_noise_shape(const cv::Mat& mono8, const Eigen::Vector2d& p, int window_px,
                                double edge_noise_ratio) {
  constexpr double kMinRatio = 1e-4;  // at most 1/sqrt(kMinRatio / edge_noise_ratio) along an edge
  const Eigen::Matrix2d G = klt_structure_tensor(mono8, p, window_px);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(G);
  const double weak = eigen.eigenvalues()[0], strong = eigen.eigenvalues()[1];  // ascending
  if (!(strong > 0.0) || weak >= edge_noise_ratio * strong) return Eigen::Matrix2d::Identity();
  const double r = std::max(kMinRatio, weak / strong);
  Eigen::Matrix2d shape;
  shape.row(0) = eigen.eigenvectors().col(1).transpose();  // across the edge: full weight
  shape.row(1) = std::sqrt(r / edge_noise_ratio) * eigen.eigenvectors().col(0).transpose();
  return shape;
}

StereoKltTracker::StreamLosses StereoKltTracker::track_stream(Stream* s, const cv::Mat& image,
                                                              const CameraModel& model) {
  StreamLosses losses;
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(image, pyramid, window(settings_), settings_.pyramid_levels);
  if (!s->points.empty() && !s->pyramid.empty()) {
    std::vector<cv::Point2f> next;
    std::vector<unsigned char> status;
    // No error output: OpenCV then skips a last pass over each window at
    // level 0 (the status is the same; `inside` drops points off the image).
    cv::calcOpticalFlowPyrLK(s->pyramid, pyramid, s->points, next, status, cv::noArray(),
                             window(settings_), settings_.pyramid_levels);
    std::vector<cv::Point2f> kept_prev, kept_next;
    std::vector<long> ids;
    std::vector<int> lengths;
    for (std::size_t i = 0; i < next.size(); ++i) {
      if (!status[i] || !inside(next[i], image)) continue;
      kept_prev.push_back(s->points[i]);
      kept_next.push_back(next[i]);
      ids.push_back(s->ids[i]);
      lengths.push_back(s->lengths[i] + 1);
    }
    losses.in_tracking = static_cast<int>(next.size() - kept_next.size());
    // RANSAC fundamental-matrix test between the frames (8+ points).
    if (kept_next.size() >= 8) {
      std::vector<unsigned char> inliers;
      cv::findFundamentalMat(ideal_pixels(kept_prev, model), ideal_pixels(kept_next, model),
                             cv::FM_RANSAC, settings_.ransac_px, 0.99, inliers);
      if (inliers.size() == kept_next.size()) {
        std::size_t w = 0;
        for (std::size_t i = 0; i < kept_next.size(); ++i) {
          if (!inliers[i]) continue;
          kept_next[w] = kept_next[i];
          ids[w] = ids[i];
          lengths[w] = lengths[i];
          ++w;
        }
        losses.to_ransac = static_cast<int>(kept_next.size() - w);
        kept_next.resize(w);
        ids.resize(w);
        lengths.resize(w);
      }
    }
    s->points = std::move(kept_next);
    s->ids = std::move(ids);
    s->lengths = std::move(lengths);
  }
  s->image = image;
  s->pyramid = std::move(pyramid);
  return losses;
}

int StereoKltTracker::replenish_left(const cv::Mat& image) {
  const int have = static_cast<int>(left_.points.size());
  if (have >= settings_.min_features && !first_) return 0;
  // Corners are detected on a pyramid level (a binomial blur and
  // subsampling per level: sensor noise, white, loses ~3.7x in amplitude per
  // level, texture of a few pixels and more keeps its contrast) and tracked at
  // full resolution; KLT needs a trackable window, not a corner's exact spot.
  cv::Mat level_image = image;
  for (int k = 0; k < settings_.detection_level; ++k) {
    cv::Mat down;
    cv::pyrDown(level_image, down);
    level_image = down;
  }
  const float scale = static_cast<float>(1 << settings_.detection_level);
  // Cells below their share get new corners, away from the tracked ones.
  const int cells = settings_.grid_rows * settings_.grid_cols;
  const int quota = (settings_.max_features + cells - 1) / cells;
  cv::Mat mask(level_image.size(), CV_8UC1, cv::Scalar(255));
  std::vector<int> count(static_cast<std::size_t>(cells), 0);
  const double cell_w = static_cast<double>(image.cols) / settings_.grid_cols;
  const double cell_h = static_cast<double>(image.rows) / settings_.grid_rows;
  const auto cell_of = [&](const cv::Point2f& p) {
    const int c = std::min(settings_.grid_cols - 1, static_cast<int>(p.x / cell_w));
    const int r = std::min(settings_.grid_rows - 1, static_cast<int>(p.y / cell_h));
    return r * settings_.grid_cols + c;
  };
  for (const auto& p : left_.points) {
    cv::circle(mask, p / scale, static_cast<int>(settings_.min_distance_px / scale), cv::Scalar(0),
               -1);
    ++count[static_cast<std::size_t>(cell_of(p))];
  }
  std::vector<std::size_t> added;
  int room = settings_.max_features - have;
  const double min_distance2 = settings_.min_distance_px * settings_.min_distance_px;
  // Adds the corner unless it is near one added before (the mask holds the
  // tracked ones).
  const auto add = [&](const cv::Point2f& p) {
    for (const std::size_t i : added) {
      const cv::Point2f d = left_.points[i] - p;
      if (d.x * d.x + d.y * d.y < min_distance2) return false;
    }
    added.push_back(left_.points.size());
    left_.points.push_back(p);
    left_.ids.push_back(next_id_++);
    left_.lengths.push_back(1);
    --room;
    return true;
  };
  // Corners past their cell's share, for the share of cells without any
  // (sky, water, a dark girder face: half the image at 10 m).
  std::vector<std::pair<float, cv::Point2f>> spare;
  const auto stronger = [](const auto& a, const auto& b) { return a.first > b.first; };
  for (int cell = 0; cell < cells && room > 0; ++cell) {
    int want = std::min(room, quota - count[static_cast<std::size_t>(cell)]);
    if (want <= 0 && !settings_.redistribute_quota) continue;
    const int r = cell / settings_.grid_cols, c = cell % settings_.grid_cols;
    const cv::Rect rect(static_cast<int>(c * cell_w / scale), static_cast<int>(r * cell_h / scale),
                        static_cast<int>(cell_w / scale), static_cast<int>(cell_h / scale));
    // Shi-Tomasi response: the smaller eigenvalue of the gradient structure
    // tensor (as cv::goodFeaturesToTrack). A corner must pass the quality
    // level relative to the cell's best and stand noise_factor above the
    // cell's median response, the noise floor (flat areas and edges, most of
    // any cell, have a smaller eigenvalue of noise only): a cell of sky or
    // water gets no corners of sensor noise, which KLT cannot track.
    cv::Mat response;
    cv::cornerMinEigenVal(level_image(rect), response, 3, 3);
    CV_Assert(response.isContinuous());  // a fresh output: one array
    const float noise_floor =
        kth_smallest(response.ptr<float>(), response.total(), response.total() / 2);
    double best = 0.0;
    cv::minMaxLoc(response, nullptr, &best);
    const float threshold = std::max(static_cast<float>(settings_.quality_level * best),
                                     static_cast<float>(settings_.noise_factor) * noise_floor);
    // The tracking window's structure tensor (the window KLT solves with, on
    // this level): along a straight edge its smaller eigenvalue is noise only
    // and the track slides along the edge (the deck's top against the sky, a
    // shadow's border, a pier's side). On a line towards the focus of
    // expansion the slide looks like a far point that does not move, whose
    // reprojection error the window explains by turning the camera (S-shaped
    // sunny return leg at 10 m: 40 % of the candidates have a ratio under
    // 0.05; the test takes SVIO from 1.43 to 0.85 m there).
    cv::Mat eigen;
    if (settings_.min_eigen_ratio > 0.0)
      cv::cornerEigenValsAndVecs(level_image(rect), eigen,
                                 std::max(3, static_cast<int>(settings_.window_px / scale) | 1), 3);
    const auto well_conditioned = [&](int u, int v) {
      if (eigen.empty()) return true;
      const auto& e = eigen.at<cv::Vec6f>(v, u);
      const float small = std::min(e[0], e[1]), large = std::max(e[0], e[1]);
      return small >= static_cast<float>(settings_.min_eigen_ratio) * large;
    };
    cv::Mat local_max;
    cv::dilate(response, local_max, cv::Mat());
    std::vector<std::pair<float, cv::Point2f>> candidates;
    for (int v = 1; v + 1 < response.rows; ++v) {
      const float* value = response.ptr<float>(v);
      const float* peak = local_max.ptr<float>(v);
      const unsigned char* free = mask.ptr<unsigned char>(rect.y + v) + rect.x;
      for (int u = 1; u + 1 < response.cols; ++u)
        if (value[u] > threshold && value[u] == peak[u] && free[u] != 0 && well_conditioned(u, v))
          candidates.push_back({value[u], cv::Point2f(static_cast<float>(rect.x + u) * scale,
                                                      static_cast<float>(rect.y + v) * scale)});
    }
    std::sort(candidates.begin(), candidates.end(), stronger);
    for (const auto& candidate : candidates) {
      if (want <= 0 || room <= 0) {
        if (settings_.redistribute_quota) spare.push_back(candidate);
        continue;
      }
      if (add(candidate.second)) --want;
    }
  }
  // Unused shares go to the strongest spare corners anywhere.
  std::sort(spare.begin(), spare.end(), stronger);
  for (const auto& candidate : spare) {
    if (room <= 0) break;
    add(candidate.second);
  }
  if (settings_.stereo_matching == KltTrackerSettings::StereoMatching::kBootstrap)
    match_into_right(added);
  return static_cast<int>(added.size());
}

void StereoKltTracker::match_into_right(const std::vector<std::size_t>& indices) {
  if (indices.empty() || right_.pyramid.empty()) return;
  std::map<long, std::size_t> in_right;
  for (std::size_t k = 0; k < right_.ids.size(); ++k) in_right[right_.ids[k]] = k;
  // Two groups: features matched in the previous frame start from that
  // disparity, which changes by a pixel or less from frame to frame (the
  // finest level's window suffices); the others search from zero disparity on
  // the full pyramid.
  for (const bool seeded : {true, false}) {
    std::vector<std::size_t> group;
    std::vector<cv::Point2f> from, to;
    for (const std::size_t i : indices) {
      const auto seed = previous_disparity_.find(left_.ids[i]);
      if ((seed != previous_disparity_.end()) != seeded) continue;
      group.push_back(i);
      from.push_back(left_.points[i]);
      to.push_back(seeded ? left_.points[i] + seed->second : left_.points[i]);
    }
    if (group.empty()) continue;
    const int levels = seeded ? 0 : settings_.pyramid_levels;
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    std::vector<unsigned char> status, status_back;
    cv::calcOpticalFlowPyrLK(left_.pyramid, right_.pyramid, from, to, status, cv::noArray(),
                             window(settings_), levels, criteria,
                             seeded ? cv::OPTFLOW_USE_INITIAL_FLOW : 0);
    // Forward-backward check: back from the match; seeded ones start at
    // where they came from (the check still fails a match whose patch
    // differs), or, with independent_back_check, at the match itself through
    // the pyramid, so a disparity kept from frame to frame is tested afresh.
    const bool back_seeded = seeded && !settings_.independent_back_check;
    std::vector<cv::Point2f> back = back_seeded ? from : to;
    cv::calcOpticalFlowPyrLK(right_.pyramid, left_.pyramid, to, back, status_back, cv::noArray(),
                             window(settings_), back_seeded ? 0 : settings_.pyramid_levels,
                             criteria, back_seeded ? cv::OPTFLOW_USE_INITIAL_FLOW : 0);
    for (std::size_t k = 0; k < group.size(); ++k) {
      if (!status[k] || !status_back[k] || !inside(to[k], right_.image)) continue;
      const cv::Point2f d = back[k] - from[k];
      if (std::hypot(d.x, d.y) > settings_.forward_backward_px) continue;
      if (settings_.stereo_min_baseline_information > 0.0 &&
          baseline_information_ratio(
              klt_structure_tensor(left_.image, {from[k].x, from[k].y}, settings_.window_px)) <
              settings_.stereo_min_baseline_information)
        continue;
      if (settings_.stereo_epipolar_snap) {
        const Eigen::Vector2d left_px(from[k].x, from[k].y);
        const auto snapped = snap_to_epipolar_curve(
            left_model_, right_model_, *T_right_left_, left_px, {to[k].x, to[k].y},
            klt_structure_tensor(left_.image, left_px, settings_.window_px));
        if (!snapped || !inside(cv::Point2f(static_cast<float>(snapped->right_px.x()),
                                            static_cast<float>(snapped->right_px.y())),
                                right_.image))
          continue;
        to[k] = cv::Point2f(static_cast<float>(snapped->right_px.x()),
                            static_cast<float>(snapped->right_px.y()));
      }
      const long id = left_.ids[group[k]];
      const auto it = in_right.find(id);
      if (it != in_right.end()) {
        right_.points[it->second] = to[k];
      } else {
        right_.points.push_back(to[k]);
        right_.ids.push_back(id);
        right_.lengths.push_back(1);
      }
    }
  }
}

FrameFeatures StereoKltTracker::track(TimeNs t, const cv::Mat& left, const cv::Mat& right,
                                      const Eigen::Matrix3d* R_now_keyframe) {
  for (const auto& [image, model, name] :
       {std::tuple{&left, &left_model_, "left"}, std::tuple{&right, &right_model_, "right"}}) {
    if (image->type() != CV_8UC1 || image->cols != model->width() || image->rows != model->height())
      throw InputError(std::string("frame ") + std::to_string(t) + ": the " + name +
                       " image is not a " + std::to_string(model->width()) + "x" +
                       std::to_string(model->height()) + " mono8 image");
  }
  previous_disparity_.clear();
  if (settings_.stereo_matching == KltTrackerSettings::StereoMatching::kEveryFrame) {
    // Each feature's disparity in the last frame starts its new match.
    std::map<long, cv::Point2f> left_at;
    for (std::size_t i = 0; i < left_.ids.size(); ++i) left_at[left_.ids[i]] = left_.points[i];
    for (std::size_t k = 0; k < right_.ids.size(); ++k) {
      const auto it = left_at.find(right_.ids[k]);
      if (it != left_at.end()) previous_disparity_[right_.ids[k]] = right_.points[k] - it->second;
    }
  }
  const StreamLosses left_losses = track_stream(&left_, left, left_model_);
  if (settings_.stereo_matching == KltTrackerSettings::StereoMatching::kEveryFrame) {
    // Matches are redone from the left: only the right pyramid is needed.
    right_.points.clear();
    right_.ids.clear();
    right_.lengths.clear();
    track_stream(&right_, right, right_model_);
  } else {
    track_stream(&right_, right, right_model_);
  }
  // Keyframe: parallax and track ratio of the last keyframe's features in the
  // tracked left stream (before replenishing: new features are not among them).
  FrameFeatures out;
  out.t = t;
  {
    std::map<long, cv::Point2f> tracked;
    for (std::size_t i = 0; i < left_.points.size(); ++i) tracked[left_.ids[i]] = left_.points[i];
    std::vector<double> parallaxes;
    parallaxes.reserve(keyframe_points_.size());
    for (const auto& [id, p] : keyframe_points_) {
      const auto it = tracked.find(id);
      if (it == tracked.end()) continue;
      cv::Point2f from = p;
      if (R_now_keyframe != nullptr && settings_.keyframe_rotation_compensated) {
        const auto rotated = left_model_.project(*R_now_keyframe * left_model_.ray({p.x, p.y}));
        if (rotated)
          from = cv::Point2f(static_cast<float>(rotated->x()), static_cast<float>(rotated->y()));
      }
      parallaxes.push_back(std::hypot(it->second.x - from.x, it->second.y - from.y));
    }
    const int survived = static_cast<int>(parallaxes.size());
    out.parallax_px =
        keyframe_parallax(std::move(parallaxes), settings_.keyframe_parallax_statistic,
                          settings_.keyframe_parallax_trim);
    out.track_ratio =
        keyframe_points_.empty() ? 0.0 : static_cast<double>(survived) / keyframe_points_.size();
    out.keyframe = first_ || out.parallax_px > settings_.keyframe_parallax_px ||
                   out.track_ratio < settings_.keyframe_min_track_ratio;
  }

  out.lost_in_tracking = left_losses.in_tracking;
  out.lost_to_ransac = left_losses.to_ransac;
  const std::size_t tracked_count = left_.points.size();
  out.new_features = replenish_left(left);
  if (settings_.stereo_matching == KltTrackerSettings::StereoMatching::kEveryFrame) {
    // Re-match the features matched in the last frame (seeded by their
    // disparity) and the new ones; a feature that failed to match (occluded
    // or outside the right image) is retried at keyframes only, as its
    // search from zero disparity on the full pyramid costs four seeded ones.
    std::vector<std::size_t> indices;
    for (std::size_t i = 0; i < left_.points.size(); ++i)
      if (i >= tracked_count || out.keyframe || previous_disparity_.count(left_.ids[i]) > 0)
        indices.push_back(i);
    match_into_right(indices);
  }

  std::map<long, TrackedFeature> by_id;
  for (std::size_t i = 0; i < left_.points.size(); ++i) {
    TrackedFeature& f = by_id[left_.ids[i]];
    f.id = left_.ids[i];
    f.track_length = left_.lengths[i];
    f.left = Eigen::Vector2d(left_.points[i].x, left_.points[i].y);
    f.left_normalized = left_model_.undistort(left_model_.from_pixel(*f.left));
    if (settings_.edge_noise_ratio > 0.0)
      f.left_noise_shape =
          klt_noise_shape(left_.image, *f.left, settings_.window_px, settings_.edge_noise_ratio);
  }
  for (std::size_t i = 0; i < right_.points.size(); ++i) {
    TrackedFeature& f = by_id[right_.ids[i]];
    f.id = right_.ids[i];
    f.track_length = std::max(f.track_length, right_.lengths[i]);
    f.right = Eigen::Vector2d(right_.points[i].x, right_.points[i].y);
    f.right_normalized = right_model_.undistort(right_model_.from_pixel(*f.right));
    if (settings_.edge_noise_ratio > 0.0)
      f.right_noise_shape =
          klt_noise_shape(right_.image, *f.right, settings_.window_px, settings_.edge_noise_ratio);
    if (f.left) ++out.stereo_matches;
  }
  for (auto& [id, f] : by_id) out.features.push_back(f);

  FramePoints now;
  now.reserve(left_.points.size());
  for (std::size_t i = 0; i < left_.points.size(); ++i)
    now.push_back({left_.ids[i], left_.points[i]});
  if (out.keyframe) {
    previous_keyframe_points_ = std::move(keyframe_points_);
    previous_keyframe_t_ = keyframe_t_;
    keyframe_points_ = now;
    keyframe_t_ = t;
  }
  recent_points_.emplace_back(t, std::move(now));
  constexpr std::size_t kRecentFrames = 8;  // covers a camera-IMU delay of a few frames
  if (recent_points_.size() > kRecentFrames) recent_points_.pop_front();
  first_ = false;
  return out;
}

void StereoKltTracker::set_keyframe(const TimeNs t, const bool keyframe) {
  if (keyframe && keyframe_t_ != t) {
    for (const auto& [frame_t, points] : recent_points_) {
      if (frame_t != t) continue;
      previous_keyframe_points_ = std::move(keyframe_points_);
      previous_keyframe_t_ = keyframe_t_;
      keyframe_points_ = points;
      keyframe_t_ = t;
      return;
    }
  } else if (!keyframe && keyframe_t_ == t) {
    keyframe_points_ = std::move(previous_keyframe_points_);
    keyframe_t_ = previous_keyframe_t_;
    previous_keyframe_points_.clear();
    previous_keyframe_t_ = -1;
  }
}

}  // namespace fmc
