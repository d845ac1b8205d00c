// The window's landmarks: their observations, reprojection terms, depths
// from stereo or two views, the outlier gate, and what is reported of them.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/pose_manifold.hpp"
#include "core/so3.hpp"
#include "factors/stereo_reprojection_factor.hpp"
#include "graph/svio/sliding_window_estimator.hpp"
#include "graph/svio/sliding_window_internals.hpp"

namespace fmc {

using window_internal::evaluates_here;
using window_internal::kMinInverseDepth;
using window_internal::make_record;

namespace {

// A record's sqrt-information (row-major) from a 2x2 matrix.
std::vector<double> row_major(const Eigen::Matrix2d& m) {
  return {m(0, 0), m(0, 1), m(1, 0), m(1, 1)};
}

}  // namespace

std::unique_ptr<ceres::CostFunction> SlidingWindowEstimator::visual_cost(
    const WindowFactorSettings& family, const Eigen::Vector2d& bearing,
    const Eigen::Vector2d& observed, const Eigen::Matrix2d& noise_shape, bool right,
    TimeNs stamp) const {
  const double focal = right ? rig_.right_focal_px : rig_.left_focal_px;
  FactorRecord record =
      make_record(family, stamp,
                  StereoReprojectionMeasurement{bearing, observed, rig_.T_left_imu,
                                                right ? rig_.T_right_imu : rig_.T_left_imu}
                      .encode(),
                  row_major((focal / settings_.pixel_sigma) * noise_shape));
  const FactorType& type = *registries_.factors.at(family.type).value;
  record.keys = std::vector<StateKey>(type.state_kinds().size(), 0);
  return type.create_cost(record);
}

std::vector<SlidingWindowEstimator::Term> SlidingWindowEstimator::visual_terms(Landmark* l) {
  std::vector<Term> terms;
  Frame* anchor = frame(l->anchor);
  if (anchor == nullptr || !l->initialized) return terms;
  for (auto& [id, o] : l->observations) {
    Frame* f = frame(id);
    if (f == nullptr) continue;
    if (id == l->anchor) {
      if (o.right && settings_.depth.enabled) {
        Term t{visual_cost(settings_.depth, l->bearing, *o.right, o.right_shape, true, f->t),
               depth_loss_.get(),
               {l->depth()}};
        if (evaluates_here(*t.cost, t.blocks))
          terms.push_back(std::move(t));
        else
          ++statistics_.observations_unevaluable;
      }
      continue;
    }
    for (const bool right : {false, true}) {
      const auto& z = right ? o.right : o.left;
      const WindowFactorSettings& family = right ? settings_.right : settings_.left;
      if (!z || !family.enabled) continue;
      Term t{visual_cost(family, l->bearing, *z, o.shape(right), right, f->t),
             right ? right_loss_.get() : left_loss_.get(),
             {anchor->pose.data(), f->pose.data(), l->depth()}};
      if (!evaluates_here(*t.cost, t.blocks)) {
        ++statistics_.observations_unevaluable;
        continue;
      }
      terms.push_back(std::move(t));
    }
  }
  return terms;
}

void SlidingWindowEstimator::add_observations(Frame* f, const FrameFeatures& features) {
  for (const TrackedFeature& feature : features.features) {
    if (!feature.left_normalized && !feature.right_normalized) continue;
    if (rejected_features_.count(feature.id) != 0) continue;
    auto it = landmarks_.find(feature.id);
    if (it == landmarks_.end()) {
      // A landmark is anchored at its first left observation in a keyframe.
      if (!feature.left_normalized) continue;
      Landmark l;
      l.anchor = f->id;
      l.bearing = *feature.left_normalized;
      it = landmarks_.emplace(feature.id, std::move(l)).first;
      ++statistics_.landmarks_created;
    }
    Landmark::Observation& o = it->second.observations[f->id];
    o.left = feature.left_normalized;
    o.right = feature.right_normalized;
    o.left_shape = feature.left_noise_shape;
    o.right_shape = feature.right_noise_shape;
  }
}

double SlidingWindowEstimator::reprojection_error_px(const Eigen::Vector3d& p_IR, const Frame& f,
                                                     const Eigen::Vector2d& observed,
                                                     const Eigen::Matrix2d& noise_shape,
                                                     bool right) const {
  const Eigen::Vector3d p_cam =
      (right ? rig_.T_right_imu : rig_.T_left_imu) * (f.T_IR_imu().inverse() * p_IR);
  const double focal = right ? rig_.right_focal_px : rig_.left_focal_px;
  return p_cam.z() > 1e-3 ? focal * (noise_shape * (p_cam.head<2>() / p_cam.z() - observed)).norm()
                          : 1e9;
}

const Eigen::Matrix2d& SlidingWindowEstimator::gate_shape(const Eigen::Matrix2d& shape) const {
  static const Eigen::Matrix2d kIdentity = Eigen::Matrix2d::Identity();
  return settings_.edge_noise_in_outlier_gate ? shape : kIdentity;
}

int SlidingWindowEstimator::outlier_views(const Landmark& l) const {
  const Eigen::Vector3d p_IR = landmark_in_world(l);
  int n = 0;
  for (const auto& [id, o] : l.observations) {
    const Frame* f = frame(id);
    if (f == nullptr) continue;
    // The anchor's left observation is the landmark's bearing: exact.
    if (o.left && id != l.anchor)
      n += reprojection_error_px(p_IR, *f, *o.left, gate_shape(o.left_shape), false) >
           settings_.outlier_px;
    if (o.right)
      n += reprojection_error_px(p_IR, *f, *o.right, gate_shape(o.right_shape), true) >
           settings_.outlier_px;
  }
  return n;
}

Eigen::Vector3d SlidingWindowEstimator::landmark_in_world(const Landmark& l) const {
  const Frame* anchor = frame(l.anchor);
  const Eigen::Vector3d p_left = l.bearing.homogeneous() / l.inverse_depth;
  return anchor->T_IR_imu() * (rig_.T_left_imu.inverse() * p_left);
}

void SlidingWindowEstimator::initialize_landmarks(const Frame& newest) {
  const Pose T_imu_left = rig_.T_left_imu.inverse();
  for (auto& [id, l] : landmarks_) {
    if (l.initialized) continue;
    const Frame* anchor = frame(l.anchor);
    if (anchor == nullptr) continue;
    const Landmark::Observation& at_anchor = l.observations.at(l.anchor);
    std::optional<Eigen::Vector3d> p_left;
    if (at_anchor.right) {
      p_left =
          triangulate_stereo(l.bearing, *at_anchor.right, T_right_left_, settings_.triangulation);
      if (!p_left && settings_.far_point_disparity_px > 0.0) {
        // Beyond the baseline's reach when the right ray is the left one's
        // direction within noise: start at the far limit; the stereo depth
        // factor keeps the inverse depth near zero, the bearings hold rotation.
        const Eigen::Vector3d ray_right = T_right_left_.q * l.bearing.homogeneous();
        const double disparity_px =
            ray_right.z() > 0.0
                ? rig_.right_focal_px *
                      (ray_right.head<2>() / ray_right.z() - *at_anchor.right).norm()
                : 1e9;
        if (disparity_px < settings_.far_point_disparity_px) {
          p_left = Eigen::Vector3d(l.bearing.homogeneous()) * settings_.triangulation.max_depth_m;
          ++statistics_.far_landmarks;
        }
      }
    }
    if (!p_left && settings_.two_view_landmarks && newest.id != l.anchor) {
      // Two views: the anchor's left camera and the newest keyframe's cameras.
      const auto it = l.observations.find(newest.id);
      if (it != l.observations.end()) {
        const Pose T_IR_anchor_left = anchor->T_IR_imu() * T_imu_left;
        for (const bool right : {false, true}) {
          const auto& z = right ? it->second.right : it->second.left;
          if (!z || p_left) continue;
          const Pose T_IR_cam =
              newest.T_IR_imu() * (right ? rig_.T_right_imu : rig_.T_left_imu).inverse();
          if ((T_IR_cam.p - T_IR_anchor_left.p).norm() < settings_.two_view_min_baseline_m)
            continue;
          const Pose T_cam_anchor = T_IR_cam.inverse() * T_IR_anchor_left;
          const Eigen::Vector3d ray_anchor = T_cam_anchor.q * l.bearing.homogeneous();
          const double angle = std::acos(
              std::clamp(ray_anchor.normalized().dot(z->homogeneous().normalized()), -1.0, 1.0));
          if (angle < settings_.min_triangulation_angle_rad) continue;
          p_left = triangulate_stereo(l.bearing, *z, T_cam_anchor, settings_.triangulation);
        }
      }
    }
    if (p_left) {
      l.inverse_depth = 1.0 / p_left->z();
      l.initialized = true;
      // A depth that the landmark's other views contradict (a two-view angle
      // made by rotation error in a turn in place, a wrong stereo match) would
      // enter the solve with residuals of hundreds of pixels and drag the
      // window's velocity and biases (S-shaped sunny, the turn at 10 m:
      // 1 m/s and 0.4 m/s^2 in one solve). Such a landmark waits.
      if (settings_.validate_new_landmarks && outlier_views(l) >= settings_.max_landmark_outliers) {
        l.initialized = false;
        ++statistics_.initializations_refused;
      }
    }
  }
}

void SlidingWindowEstimator::remove_outliers() {
  double squares = 0.0;  // of the errors in pixels, for the chi-square signal
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    if (!l.initialized) {
      ++it;
      continue;
    }
    const double depth = 1.0 / l.inverse_depth;
    // Far points stay (the solve bounds every depth at 1 km, kMinInverseDepth).
    const bool too_far =
        settings_.far_point_disparity_px <= 0.0 && depth > settings_.triangulation.max_depth_m;
    if (!(l.inverse_depth > 0.0) || depth < settings_.triangulation.min_depth_m || too_far) {
      it = landmarks_.erase(it);
      ++statistics_.outliers_removed;
      continue;
    }
    const Eigen::Vector3d p_IR = landmark_in_world(l);
    for (auto& [id, o] : l.observations) {
      const Frame* f = frame(id);
      if (f == nullptr) continue;
      for (const bool right : {false, true}) {
        auto& z = right ? o.right : o.left;
        if (!z || (!right && id == l.anchor)) continue;
        const double error_px =
            reprojection_error_px(p_IR, *f, *z, gate_shape(o.shape(right)), right);
        ++solve_signals_.observations.checked;
        const bool newest = f == frames_.back().get();
        solve_signals_.newest_observations.checked += newest;
        squares += std::min(error_px * error_px, 1e6);
        if (error_px > settings_.outlier_px) {
          ++solve_signals_.observations.rejected;
          solve_signals_.newest_observations.rejected += newest;
          z.reset();
          ++statistics_.outliers_removed;
          ++l.outliers;
        }
      }
    }
    if (l.outliers >= settings_.max_landmark_outliers) {
      // A point that keeps disagreeing moves (water, an occluding contour):
      // drop it and ignore its track from now on.
      rejected_features_.insert(it->first);
      if (rejected_features_.size() > 4096) rejected_features_.erase(rejected_features_.begin());
      it = landmarks_.erase(it);
      ++statistics_.landmarks_rejected;
      continue;
    }
    ++it;
  }
  if (solve_signals_.observations.checked > 0)
    solve_signals_.reprojection_chi2 =
        squares /
        (2.0 * settings_.pixel_sigma * settings_.pixel_sigma * solve_signals_.observations.checked);
}

std::vector<std::pair<long, Eigen::Vector3d>> SlidingWindowEstimator::landmark_points() const {
  std::vector<std::pair<long, Eigen::Vector3d>> out;
  for (const auto& [id, l] : landmarks_) {
    if (l.initialized && frame(l.anchor) != nullptr) out.emplace_back(id, landmark_in_world(l));
  }
  return out;
}

std::vector<WindowLandmark> SlidingWindowEstimator::window_landmarks() const {
  static const Eigen::Matrix2d kPlainPixels = Eigen::Matrix2d::Identity();
  std::vector<WindowLandmark> out;
  for (const auto& [id, l] : landmarks_) {
    const Frame* anchor = frame(l.anchor);
    if (!l.initialized || anchor == nullptr) continue;
    WindowLandmark w;
    w.id = id;
    w.anchor_t = anchor->t;
    w.bearing = l.bearing;
    w.depth_m = 1.0 / l.inverse_depth;
    w.p_IR = landmark_in_world(l);
    double squares = 0.0;
    int views = 0;
    for (const auto& [frame_id, o] : l.observations) {
      const Frame* f = frame(frame_id);
      if (f == nullptr) continue;
      w.other_frames += frame_id != l.anchor && (o.left || o.right);
      for (const bool right : {false, true}) {
        const auto& observed = right ? o.right : o.left;
        if (!observed || (!right && frame_id == l.anchor)) continue;  // the bearing itself
        const double e = reprojection_error_px(w.p_IR, *f, *observed, kPlainPixels, right);
        squares += e * e;
        ++views;
        w.right_views += right;
      }
    }
    w.rms_px = views > 0 ? std::sqrt(squares / views) : 0.0;
    out.push_back(w);
  }
  return out;
}

}  // namespace fmc
