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
  // exceed noise_factor times their cell's median response (the noise floor).
  // Zigzag cloudy, frame pairs from fresh detections: at level 0 without the
  // floor 19 % of tracks under the bridge and 44 % beside it at 10 m (sky
  // noise) are RANSAC outliers; at level 1 with 10, 2-3 % (with 5, 8-30 %;
  // with 15, 2 % and a fifth fewer corners). Whole flight, SVIO APE RMSE:
  // 1.14 m before, 0.46 m with 10, 0.87 m with 15 (max_depth_m 60).
  int detection_level = 1;
  double noise_factor = 10.0;
  // A corner's tracking window must have a smaller eigenvalue of its structure
  // tensor at least this fraction of the larger one (0, the default, turns
  // the test off): edges are not corners. Cells without corners of their own
  // (sky: half the image at 10 m) give their share of max_features to the
  // strongest corners elsewhere with redistribute_quota (the default keeps
  // every cell to its share). SVIO APE RMSE (m), Zigzag sunny / cloudy,
  // S-shaped sunny / cloudy, whole flights rendered once (2026-12-18):
  //   defaults                    0.844 0.316 1.430 0.305  (sum 2.90)
  //   min_eigen_ratio 0.02        0.655 1.152 0.393 0.481  (2.68)
  //   min_eigen_ratio 0.05        0.861 1.555 0.854 0.800  (4.07)
  //   redistribute_quota          1.065 0.506 0.667 0.625  (2.86)
  //   both (0.02)                 0.559 1.522 0.833 0.840  (3.75)
  // Rejecting edges helps on sunny days (the deck's top against the sky,
  // shadow borders are edges KLT slides along) and hurts on cloudy ones, where
  // the far field's soft patch borders are most of the corners at 10 m; each
  // change redraws the return leg's yaw walk (1-4 deg), so no default moved on
  // four flights.
  double min_eigen_ratio = 0.0;
  bool redistribute_quota = false;
  // Edge-aware pixel noise (0: off). KLT's position error has covariance
  // sigma_I^2 G^-1, G the tracking window's structure tensor: along a straight
  // edge (small eigenvalue ratio r = l_min / l_max) the track slides. A point
  // with r below this keeps full weight across the edge and gets sigma *
  // sqrt(edge_noise_ratio / r) along it (r clipped at 1e-4), as
  // TrackedFeature::*_noise_shape; the window whitens with it. Edges stay in
  // (cloudy far fields need them) but their slide no longer counts. Sunny
  // Zigzag (2026-12-18, whole flight), SVIO APE RMSE: 0.844 m off; 0.853 m
  // with 0.05 (the outlier gates in plain pixels, the default); 2.138 m with
  // the gates in the shapes too (svio.window.edge_noise_in_outlier_gate),
  // which keeps tracks that slide by more than the gate. So the slide along
  // edges is not what walks that flight's yaw; off by default.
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
  // (baseline_information_ratio; 0: off). Along a near-horizontal edge the
  // disparity is not measured: in the sunny turn at 10 m the stereo matches
  // more than 2 px off the true disparity all lie below 0.2 (and 38 % of the
  // good ones).
  double stereo_min_baseline_information = 0.0;
  // Move each left-right match onto its epipolar curve (the rig's calibrated
  // extrinsic; frontends/stereo_epipolar.hpp) in the metric of its window's
  // structure tensor: a match that slid along an oblique edge comes back to
  // where the edge meets the curve, one behind infinity is dropped. In the
  // sunny turn at 10 m (stereo_truth), kept matches more than 1 px off the
  // true disparity 16.1 % -> 11.6 %, new ones 42.3 % -> 28.1 %. But SVIO APE
  // RMSE (2026-12-21, seed 1, max_solver_time_s 1): sunny Zigzag 0.844 -> 20.6 m
  // (the window kept 0.5 m/s through the hover turn at 10 m and diverged
  // after it), sunny S-shaped 1.430 -> 1.876 m. Off by default.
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
  // the paper states it) or the median, which a few tracks sliding along an
  // edge (tens of pixels off the rotation in a turn) do not move. In the turns
  // at 10 m beside the deck six such tracks of 60 make a keyframe every 2-4
  // frames (mean 10.5 px, median under 1 px after 11 deg); the window then
  // spans 1 s of rotation and its accelerometer bias swings by 0.1 m/s^2 from
  // solve to solve. SVIO APE RMSE (m), max_solver_time_s 1, 2026-12-18,
  // mean / median: Zigzag sunny 0.844 / 1.316, cloudy 0.316 / 0.993, S-shaped
  // sunny 1.430 / 0.965, cloudy 0.305 / 0.271; the two failures of the
  // weights study: Zigzag sunny seed 4 7.46 / 0.939, S-shaped sunny seed 5
  // (first 200 s) 16.09 / 0.628. The median ends both failures but costs the
  // Zigzags (fewer keyframes in forward flight), so the mean stays the default.
  // `trimmed_mean` drops the largest and smallest `trim` fraction first: the
  // sliding tracks go, the spread of depths in forward flight mostly stays.
  // Measured (2026-12-21, trim 0.2): Zigzag sunny 4.446 (the window held its
  // velocity at zero after the turn at 10 m: far points at near depths,
  // experiments/table5/README.md), S-shaped sunny 0.726, Zigzag cloudy
  // 1.533, S-shaped cloudy 0.613, Zigzag sunny seed 4 0.748, S-shaped sunny
  // seed 5 (200 s) 0.629.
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
