#include "graph/tags/tag_search.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace fmc {
namespace {

cv::Rect whole(const CameraModel& model) { return {0, 0, model.width(), model.height()}; }

}  // namespace

TagSearchCamera::TagSearchCamera(CameraModel camera)
    : model(std::move(camera)),
      normalized_lo(Eigen::Vector2d::Constant(1e9)),
      normalized_hi(Eigen::Vector2d::Constant(-1e9)) {
  const auto take = [&](double u, double v) {
    const Eigen::Vector3d r = model.ray(Eigen::Vector2d(u, v));
    const Eigen::Vector2d n = r.head<2>() / r.z();
    normalized_lo = normalized_lo.cwiseMin(n);
    normalized_hi = normalized_hi.cwiseMax(n);
  };
  // The border sampled every 8 pixels.
  const double w = model.width() - 1, h = model.height() - 1;
  for (double u = 0; u <= w; u += 8) take(u, 0), take(u, h);
  for (double v = 0; v <= h; v += 8) take(0, v), take(w, v);
  take(w, h);
}

TagSearchSettings read_tag_search_settings(const ConfigNode& n) {
  n.expect_keys({"predicted", "full_frame_every", "sigma_scale", "margin_px", "fix_sigma_m",
                 "fix_sigma_rad", "drift_per_m", "max_rate_rad_s", "max_position_sigma_m",
                 "max_view_angle_deg", "min_tag_px"});
  TagSearchSettings s;
  s.predicted = n.get_or("predicted", s.predicted);
  s.full_frame_every = n.get_or("full_frame_every", s.full_frame_every);
  if (s.full_frame_every < 1) n["full_frame_every"].fail("must be at least 1 (frames)");
  const auto non_negative = [&](const char* key, double* value) {
    *value = n.get_or(key, *value);
    if (!(*value >= 0.0)) n[key].fail("must be zero or positive");
  };
  non_negative("sigma_scale", &s.sigma_scale);
  non_negative("margin_px", &s.margin_px);
  non_negative("fix_sigma_m", &s.fix_sigma_m);
  non_negative("fix_sigma_rad", &s.fix_sigma_rad);
  non_negative("drift_per_m", &s.drift_per_m);
  non_negative("max_rate_rad_s", &s.max_rate_rad_s);
  non_negative("min_tag_px", &s.min_tag_px);
  s.max_view_angle_deg = n.get_or("max_view_angle_deg", s.max_view_angle_deg);
  if (!(s.max_view_angle_deg > 0.0 && s.max_view_angle_deg <= 180.0))
    n["max_view_angle_deg"].fail("expected more than 0 and at most 180 (degrees)");
  s.max_position_sigma_m = n.get_or("max_position_sigma_m", s.max_position_sigma_m);
  if (!(s.max_position_sigma_m > 0.0)) n["max_position_sigma_m"].fail("must be positive (m)");
  return s;
}

std::vector<cv::Rect> predicted_tag_regions(const TagMap& map, const TagSearchCamera& camera,
                                            const Pose& T_world_cam, double position_sigma_m,
                                            double rotation_sigma_rad,
                                            const TagSearchSettings& settings) {
  const CameraModel& model = camera.model;
  const Pose T_cam_world = T_world_cam.inverse();
  const double k = settings.sigma_scale;
  // Closer than this a tag reaches around the camera: search it all.
  constexpr double kMinDepthM = 0.05;
  std::vector<cv::Rect> regions;
  for (const TagBundle& bundle : map.bundles) {
    for (const TagInBundle& tag : bundle.tags) {
      const Pose T_cam_tag = T_cam_world * bundle.T_world_bundle * tag.T_bundle_tag;
      // The camera as the tag sees it (z out of the tag towards the viewer),
      // with the pose's uncertainty on the tag's side.
      const Eigen::Vector3d p_tag_cam = T_cam_tag.inverse().p;
      const double distance = p_tag_cam.norm();
      const double nearest = std::max(distance - k * position_sigma_m, 1e-3);
      const double angle_slack = k * (position_sigma_m / nearest + rotation_sigma_rad);
      if (distance > 0.0 &&
          std::acos(std::clamp(p_tag_cam.z() / distance, -1.0, 1.0)) - angle_slack >
              settings.max_view_angle_deg * M_PI / 180.0)
        continue;
      if (model.focal_x() * tag.size_m / nearest < settings.min_tag_px) continue;
      // The black square and its one-cell white quiet zone (tag36h11: 8 cells
      // across the black square, so 10/8 of its edge).
      const double half = 0.5 * tag.size_m * 10.0 / 8.0;
      Eigen::Vector2d box_lo = Eigen::Vector2d::Constant(1e9);
      Eigen::Vector2d box_hi = Eigen::Vector2d::Constant(-1e9);
      int behind = 0;
      double min_depth = 1e9;
      for (const double sx : {-1.0, 1.0}) {
        for (const double sy : {-1.0, 1.0}) {
          const Eigen::Vector3d p = T_cam_tag * Eigen::Vector3d(sx * half, sy * half, 0.0);
          if (p.z() < kMinDepthM) {
            ++behind;
            continue;
          }
          min_depth = std::min(min_depth, p.z());
          const Eigen::Vector2d n = p.head<2>() / p.z();
          box_lo = box_lo.cwiseMin(n);
          box_hi = box_hi.cwiseMax(n);
        }
      }
      if (behind == 4) continue;
      if (behind > 0) return {whole(model)};
      // A position error e at depth z turns the view by e / z; a rotation
      // error turns it by itself (tan is near the angle within the field).
      const double grow = k * (position_sigma_m / min_depth + rotation_sigma_rad) +
                          settings.margin_px / model.focal_x();
      const Eigen::Vector2d lo =
          (box_lo - Eigen::Vector2d::Constant(grow)).cwiseMax(camera.normalized_lo);
      const Eigen::Vector2d hi =
          (box_hi + Eigen::Vector2d::Constant(grow)).cwiseMin(camera.normalized_hi);
      if ((lo.array() >= hi.array()).any()) continue;
      // The clipped box's outline in pixels (the distortion bends its edges).
      Eigen::Vector2d plo = Eigen::Vector2d::Constant(1e9), phi = Eigen::Vector2d::Constant(-1e9);
      constexpr int kSteps = 8;
      for (int i = 0; i <= kSteps; ++i) {
        const double a = static_cast<double>(i) / kSteps;
        const Eigen::Vector2d x = lo + a * (hi - lo);
        for (const Eigen::Vector2d& n :
             {Eigen::Vector2d(x.x(), lo.y()), Eigen::Vector2d(x.x(), hi.y()),
              Eigen::Vector2d(lo.x(), x.y()), Eigen::Vector2d(hi.x(), x.y())}) {
          const Eigen::Vector2d px = model.to_pixel(model.distort(n));
          plo = plo.cwiseMin(px);
          phi = phi.cwiseMax(px);
        }
      }
      const cv::Rect r = cv::Rect(cv::Point(static_cast<int>(std::floor(plo.x())),
                                            static_cast<int>(std::floor(plo.y()))),
                                  cv::Point(static_cast<int>(std::ceil(phi.x())) + 1,
                                            static_cast<int>(std::ceil(phi.y())) + 1)) &
                         whole(model);
      if (r.area() > 0) regions.push_back(r);
    }
  }
  return regions;
}

TagSearchPlanner::TagSearchPlanner(TagSearchSettings settings, const CameraChain& cameras,
                                   TagMap map)
    : settings_(settings), map_(std::move(map)) {
  for (std::size_t i = 0; i < 2 && i < cameras.cameras.size(); ++i) {
    cameras_.emplace_back(CameraModel(cameras.cameras[i]));
    T_imu_cam_.push_back(cameras.cameras[i].T_cam_imu.inverse());
  }
}

void TagSearchPlanner::observe_pose(const Pose& T_world_body, double speed_m_s) {
  if (T_world_body_) path_since_fix_m_ += (T_world_body.p - T_world_body_->p).norm();
  T_world_body_ = T_world_body;
  speed_m_s_ = speed_m_s;
}

void TagSearchPlanner::on_fix() {
  fixed_ = true;
  path_since_fix_m_ = 0.0;
}

void TagSearchPlanner::on_restart() { fixed_ = false; }

TagSearch TagSearchPlanner::next(double dt_s, const std::optional<Pose>& T_pose_now,
                                 double unpropagated_s) {
  TagSearch search;
  const double unknown_s = T_pose_now ? std::max(0.0, unpropagated_s) : dt_s;
  const double position_sigma =
      settings_.fix_sigma_m + settings_.drift_per_m * path_since_fix_m_ + speed_m_s_ * unknown_s;
  const double rotation_sigma = settings_.fix_sigma_rad + settings_.max_rate_rad_s * unknown_s;
  const bool unsure = !T_world_body_ || !fixed_ || position_sigma > settings_.max_position_sigma_m;
  if (!settings_.predicted || unsure || ++frames_since_full_ >= settings_.full_frame_every ||
      cameras_.size() < 2) {
    frames_since_full_ = 0;
    ++full_frames_;
    return search;
  }
  search.full_frame = false;
  const Pose T_world_now = T_pose_now ? *T_world_body_ * *T_pose_now : *T_world_body_;
  for (std::size_t i = 0; i < 2; ++i) {
    search.regions[i] = predicted_tag_regions(map_, cameras_[i], T_world_now * T_imu_cam_[i],
                                              position_sigma, rotation_sigma, settings_);
  }
  if (search.empty())
    ++skipped_frames_;
  else
    ++region_frames_;
  return search;
}

}  // namespace fmc
