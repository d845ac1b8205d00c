// The SVIO frontend (paper Sec. 3.2.1): Shi-Tomasi corners on a uniform grid,
// pyramidal KLT in time on the left and on the right stream separately, and
// left-right KLT with a forward-backward check to give the first frame's and
// newly detected features their stereo match (`stereo_matching: bootstrap`,
// the paper's choice) or to re-match on every frame (`every_frame`, the
// VINS-Fusion style). Outliers are rejected with a RANSAC fundamental-matrix
// test per stream. A frame is a keyframe when the mean parallax since the
// last keyframe exceeds parallax_px or fewer than min_track_ratio of the last
// keyframe's features survive. Works on raw distorted images; features carry
// their undistorted normalized coordinates through the calibrated model.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "core/pose.hpp"
#include "core/time.hpp"
#include "frontends/frame_features.hpp"

namespace fmc {

struct KltTrackerSettings {
  int max_features = 200;  // per image
  int min_features = 150;  // replenish when fewer are tracked
  int grid_rows = 4, grid_cols = 6;
  double min_distance_px = 20.0;
  double quality_level = 0.01;  // Shi-Tomasi, relative to the cell's best corner
  // Corners are detected on this pyramid level (0: full resolution) and must
  // exceed noise_factor times their cell's median response (the noise floor):
  // a cell of sky or water gets no corners of sensor noise. The measurements
  // behind every default here: docs/decisions/klt_frontend.md.
  int detection_level = 1;
  double noise_factor = 10.0;
  // A corner's tracking window must have a smaller eigenvalue of its structure
  // tensor at least this fraction of the larger one (0: off): edges are not
  // corners. Cells without corners of their own give their share of
  // max_features to the strongest corners elsewhere with redistribute_quota.
  double min_eigen_ratio = 0.0;
  bool redistribute_quota = false;
  // Edge-aware pixel noise (0: off). KLT's position error has covariance
  // sigma_I^2 G^-1, G the tracking window's structure tensor: along a straight
  // edge (eigenvalue ratio r = l_min / l_max) the track slides. A point with r
  // below this keeps full weight across the edge and gets sigma *
  // sqrt(edge_noise_ratio / r) along it (r clipped at 1e-4), as
  // TrackedFeature::*_noise_shape; the window whitens with it.
  double edge_noise_ratio = 0.0;
  int window_px = 21;
  int pyramid_levels = 3;
  double forward_backward_px = 0.5;  // left-right check
  double ransac_px = 1.0;            // fundamental-matrix inlier threshold
  // every_frame seeds each left-right match with the feature's last
  // disparity; its check back from where it came from starts at the answer,
  // so a wrong disparity, once matched, stays. True: the way back starts at
  // the match through the pyramid (unseeded), testing the disparity afresh.
  bool independent_back_check = false;
  // A stereo match needs the window's information on a shift along the
  // baseline (x), with y free, to be at least this fraction of its strongest
  // (baseline_information_ratio; 0: off): along a near-horizontal edge the
  // disparity is not measured.
  double stereo_min_baseline_information = 0.0;
  // Move each left-right match onto its epipolar curve (the rig's calibrated
  // extrinsic; frontends/stereo_epipolar.hpp) in the metric of its window's
  // structure tensor: a match that slid along an oblique edge comes back to
  // where the edge meets the curve, one behind infinity is dropped.
  bool stereo_epipolar_snap = false;
  enum class StereoMatching {
    kBootstrap,
    kEveryFrame
  } stereo_matching = StereoMatching::kBootstrap;
  double keyframe_parallax_px = 10.0;
  double keyframe_min_track_ratio = 0.5;
  // Parallax measured after removing the gyro's rotation (when the caller
  // gives it); false measures raw parallax, as the paper states it.
  bool keyframe_rotation_compensated = true;
  // The parallax statistic over the keyframe's tracked features: the mean (as
  // the paper states it), the median, which a few tracks sliding along an
  // edge do not move, or the trimmed mean, which drops the largest and
  // smallest `trim` fraction first.
  enum class ParallaxStatistic { kMean, kMedian, kTrimmedMean };
  ParallaxStatistic keyframe_parallax_statistic = ParallaxStatistic::kMean;
  double keyframe_parallax_trim = 0.2;  // each end, for kTrimmedMean
};

KltTrackerSettings read_klt_tracker_settings(const ConfigNode& node);

// The keyframe parallax of the features tracked since the last keyframe:
// their mean, median or trimmed mean (`trim` of them dropped at each end);
// 0 without features.
double keyframe_parallax(std::vector<double> per_feature_px,
                         KltTrackerSettings::ParallaxStatistic statistic, double trim = 0.2);

// The structure tensor G = sum grad I grad I^T over a KLT window at `p`.
Eigen::Matrix2d klt_structure_tensor(const cv::Mat& mono8, const Eigen::Vector2d& p, int window_px);
// det G / (G_yy lambda_max(G)): the information on a shift along x (y free)
// relative to the strongest direction; 1 at a corner or a vertical edge, the
// eigenvalue ratio at a horizontal edge, 0 without texture.
double baseline_information_ratio(const Eigen::Matrix2d& G);

// The square-root information shape of a KLT point at `p` in `mono8` with a
// window of window_px: identity, or diag(1, sqrt(r / edge_noise_ratio)) in the
// eigenbasis of the window's structure tensor (strong, weak) when its
// eigenvalue ratio r is below edge_noise_ratio.
Eigen::Matrix2d klt_noise_shape(const cv::Mat& mono8, const Eigen::Vector2d& p, int window_px,
                                double edge_noise_ratio);

class StereoKltTracker {
 public:
  // `T_right_left` (the rig's extrinsic) is needed by stereo_epipolar_snap.
  StereoKltTracker(KltTrackerSettings settings, const CameraModel& left, const CameraModel& right,
                   std::optional<Pose> T_right_left = std::nullopt);
  // `R_now_keyframe`, when given, rotates left-camera vectors of the last
  // keyframe into this frame's (from the gyro): the keyframe parallax is then
  // measured after removing rotation, which moves features without making
  // them triangulable (VINS-Mono's rotation-compensated parallax).
  FrameFeatures track(TimeNs t, const cv::Mat& left, const cv::Mat& right,
                      const Eigen::Matrix3d* R_now_keyframe = nullptr);
  // The estimator has the last word on keyframes (it adds one after a
  // maximum interval and drops one whose solve diverged): the parallax and
  // track-ratio reference then follows its decision for the frame at `t`, so
  // that parallax is measured from the keyframe the gyro rotation is from.
  void set_keyframe(TimeNs t, bool keyframe);

 private:
  struct Stream {
    cv::Mat image;
    std::vector<cv::Mat> pyramid;
    std::vector<cv::Point2f> points;
    std::vector<long> ids;
    std::vector<int> lengths;
  };
  struct StreamLosses {
    int in_tracking = 0, to_ransac = 0;
  };
  StreamLosses track_stream(Stream* stream, const cv::Mat& image, const CameraModel& model);
  // Returns how many features it added.
  int replenish_left(const cv::Mat& image);
  void match_into_right(const std::vector<std::size_t>& left_indices);

  KltTrackerSettings settings_;
  const CameraModel& left_model_;
  const CameraModel& right_model_;
  std::optional<Pose> T_right_left_;
  Stream left_, right_;
  long next_id_ = 0;
  // every_frame: right minus left of each feature matched in the last frame.
  std::map<long, cv::Point2f> previous_disparity_;
  bool first_ = true;
  // Keyframe bookkeeping: the left positions of the last keyframe's features,
  // the reference before it, and the last few frames' (for set_keyframe).
  using FramePoints = std::vector<std::pair<long, cv::Point2f>>;
  FramePoints keyframe_points_, previous_keyframe_points_;
  TimeNs keyframe_t_ = -1, previous_keyframe_t_ = -1;
  std::deque<std::pair<TimeNs, FramePoints>> recent_points_;
};

}  // namespace fmc
