// Where the ATM looks for tags (issue 36): from the tag map and the latest
// world pose, the image regions each mapped tag can fall in, grown by the
// pose's uncertainty; the full frame only every `full_frame_every` frames, and
// whenever the prediction is unsure (no world pose yet, after an SVIO
// restart, a pose uncertainty beyond `max_position_sigma_m`). A frame whose
// prediction holds no tag in either camera is not searched at all.
//
// The uncertainty is the last fix's (`fix_sigma_*`) grown by SVIO's drift over
// the path flown since (`drift_per_m` of it, a bound on the odometry's drift:
// experiments/robustness) and by the motion between the pose used (the
// previous frame's, carried to the frame by the IMU where it can be) and the
// frame searched.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/calibration.hpp"
#include "core/camera_model.hpp"
#include "core/config.hpp"
#include "core/pose.hpp"
#include "core/tag_map.hpp"
#include "core/time.hpp"

namespace fmc {

struct TagSearchSettings {
  bool predicted = true;        // false: every frame searched in full (the reference)
  int full_frame_every = 30;    // frames; a full search at least this often
  double sigma_scale = 3.0;     // regions cover this many sigmas of the pose
  double margin_px = 16.0;      // around each tag beyond its quiet zone
  double fix_sigma_m = 0.1;     // a fix's position uncertainty
  double fix_sigma_rad = 0.01;  // ... and its rotation's
  double drift_per_m = 0.02;    // position sigma gained per metre flown since a fix
  double max_rate_rad_s = 1.5;  // rotation rate bound over what the pose used leaves out
  // Beyond this the prediction means nothing (3 sigma: 15 m): the full frame.
  // Below it the regions grow with the uncertainty (over the whole image where
  // a tag can be).
  double max_position_sigma_m = 5.0;
  // Tags that cannot be detected are not searched for: seen at more than this
  // angle from their normal (or from behind), or smaller than min_tag_px
  // across at their nearest possible distance. tag36h11's black square is 8
  // cells: under 8 px a cell is under a pixel and the code cannot be read;
  // 6 px leaves room for the projection's error (experiments/pipeline_benchmark).
  double max_view_angle_deg = 80.0;
  double min_tag_px = 6.0;
};

TagSearchSettings read_tag_search_settings(const ConfigNode& node);

// What to search in one stereo frame.
struct TagSearch {
  bool full_frame = true;                        // both whole images
  std::array<std::vector<cv::Rect>, 2> regions;  // else these (left, right); none: skip
  bool empty() const { return !full_frame && regions[0].empty() && regions[1].empty(); }
};

// A camera and the box of undistorted normalized coordinates its image spans
// (its border's rays), computed once.
struct TagSearchCamera {
  explicit TagSearchCamera(CameraModel camera);
  CameraModel model;
  Eigen::Vector2d normalized_lo, normalized_hi;
};

// The image regions (one per tag in front of the camera whose grown outline
// meets the image) where the map's tags fall for a camera at T_world_cam,
// each grown by sigma_scale times the view angle's uncertainty
// (position_sigma_m / depth + rotation_sigma_rad) plus the tag's quiet zone
// and margin_px. A tag reaching behind the camera gives the whole image.
std::vector<cv::Rect> predicted_tag_regions(const TagMap& map, const TagSearchCamera& camera,
                                            const Pose& T_world_cam, double position_sigma_m,
                                            double rotation_sigma_rad,
                                            const TagSearchSettings& settings);

class TagSearchPlanner {
 public:
  TagSearchPlanner(TagSearchSettings settings, const CameraChain& cameras, TagMap map);

  // The search for the next frame, `dt_s` after the last pose given. With
  // `T_pose_now`, the body's motion since that pose as the IMU propagates it
  // up to `unpropagated_s` before the frame, the prediction starts there and
  // only that gap's motion is unknown (max_rate_rad_s and the speed over it);
  // without, over all of dt_s.
  TagSearch next(double dt_s, const std::optional<Pose>& T_pose_now = std::nullopt,
                 double unpropagated_s = 0.0);
  // The world pose of the latest frame (the fusion's online output) and the
  // odometry's speed there.
  void observe_pose(const Pose& T_world_body, double speed_m_s);
  // An accepted fix: the uncertainty falls back to the fix's.
  void on_fix();
  // An SVIO restart: the world pose is unsure until the next fix.
  void on_restart();

  // Frames planned so far: searched in full, in regions, skipped.
  long full_frames() const { return full_frames_; }
  long region_frames() const { return region_frames_; }
  long skipped_frames() const { return skipped_frames_; }

 private:
  TagSearchSettings settings_;
  std::vector<TagSearchCamera> cameras_;
  std::vector<Pose> T_imu_cam_;
  TagMap map_;
  std::optional<Pose> T_world_body_;
  double speed_m_s_ = 0.0;
  double path_since_fix_m_ = 0.0;
  bool fixed_ = false;  // a fix since the start or the last restart
  int frames_since_full_ = 0;
  long full_frames_ = 0, region_frames_ = 0, skipped_frames_ = 0;
};

}  // namespace fmc
