#include "frontends/tag_pose.hpp"

#include <algorithm>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "core/error.hpp"
#include "core/so3.hpp"
#include "frontends/triangulation.hpp"

namespace fmc {

double PlanarTagPose::ambiguity_ratio() const { return alternative_error / std::max(error, 1e-15); }

std::vector<TagObservation> observe_tags(const std::vector<TagDetection>& detections, int camera,
                                         const CameraModel& model, const TagMap& map,
                                         int* unknown_ids) {
  std::vector<TagObservation> out;
  for (const auto& d : detections) {
    TagObservation o;
    if (!map.find(d.id, &o.bundle, &o.tag)) {
      if (unknown_ids != nullptr) ++*unknown_ids;
      continue;
    }
    o.camera = camera;
    o.detection = d;
    for (std::size_t k = 0; k < 4; ++k)
      o.normalized[k] = model.undistort(model.from_pixel(d.corners[k]));
    out.push_back(o);
  }
  return out;
}

Pose pose_from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  const double angle = r.norm();
  const Eigen::Quaterniond q = angle < 1e-15
                                   ? Eigen::Quaterniond::Identity()
                                   : Eigen::Quaterniond(Eigen::AngleAxisd(angle, r / angle));
  return Pose(t, q);
}

Eigen::Vector3d tag_corner(double size_m, std::size_t k) {
  const double h = 0.5 * size_m;
  const double x[4] = {-h, h, h, -h}, y[4] = {-h, -h, h, h};
  return {x[k], y[k], 0.0};
}

PlanarTagPose estimate_tag_pose(const TagObservation& o, double tag_size_m) {
  // SOLVEPNP_IPPE_SQUARE wants the corners (-s/2, s/2), (s/2, s/2),
  // (s/2, -s/2), (-s/2, -s/2): ours are ordered (-,-), (+,-), (+,+), (-,+).
  const double h = 0.5 * tag_size_m;
  const std::vector<cv::Point3d> object = {{-h, h, 0.0}, {h, h, 0.0}, {h, -h, 0.0}, {-h, -h, 0.0}};
  std::vector<cv::Point2d> image;
  for (const std::size_t k : {3u, 2u, 1u, 0u})
    image.emplace_back(o.normalized[k].x(), o.normalized[k].y());
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat errors;
  cv::solvePnPGeneric(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvecs, tvecs, false,
                      cv::SOLVEPNP_IPPE_SQUARE, cv::noArray(), cv::noArray(), errors);
  if (rvecs.empty() || errors.empty())
    throw Error("tag pose: the planar pose solver found no pose for a tag of " +
                std::to_string(tag_size_m) + " m (degenerate corners or size)");
  PlanarTagPose out;
  out.T_cam_tag = pose_from_rvec_tvec(rvecs[0], tvecs[0]);
  out.error = errors.at<double>(0);
  if (rvecs.size() > 1) {
    out.T_cam_tag_alternative = pose_from_rvec_tvec(rvecs[1], tvecs[1]);
    out.alternative_error = errors.at<double>(1);
  } else {
    out.T_cam_tag_alternative = out.T_cam_tag;
    out.alternative_error = out.error;
  }
  return out;
}

Pose union_bundle_pose(const std::vector<Pose>& measurements) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  std::vector<Eigen::Quaterniond> q;
  for (const auto& m : measurements) {
    p += m.p;
    q.push_back(m.q);
  }
  p /= static_cast<double>(measurements.size());
  const std::vector<double> weights(measurements.size(), 1.0);
  return Pose(p, average_quaternions(q.data(), weights.data(), q.size()));
}

double union_cost(const Pose& T_est, const std::vector<Pose>& measurements) {
  double cost = 0.0;
  for (const auto& m : measurements)  // Eq. 19, squared
    cost += (T_est.p - m.p).squaredNorm() + (T_est.q.conjugate() * m.q).vec().squaredNorm();
  return cost;
}

// Summed squared reprojection error (normalized units) of every candidate
// tag's corners under a bundle pose; corners behind the camera count 1 each.
double bundle_reprojection(const Pose& T_cam_bundle,
                           const std::vector<TagPoseCandidates>& candidates) {
  double sum = 0.0;
  for (const auto& c : candidates) {
    for (std::size_t k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = T_cam_bundle * c.corners_in_bundle[k];
      sum += p.z() > 1e-6 ? (p.head<2>() / p.z() - c.observed_normalized[k]).squaredNorm() : 1.0;
    }
  }
  return sum;
}

BundleUnion union_bundle_pose(const std::vector<TagPoseCandidates>& candidates,
                              UnionChoice choice) {
  const std::size_t n = std::min<std::size_t>(candidates.size(), 10);  // 2^10 choices at most
  std::vector<Pose> chosen(candidates.size());
  // (Eq. 18 cost, summed reprojection error) of a choice, and its union.
  const auto union_of = [&](unsigned mask, std::pair<double, double>* key) {
    double reprojection = 0.0;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      const unsigned pick = i < n ? (mask >> i) & 1u : 0u;
      chosen[i] = candidates[i].T_cam_bundle[pick];
      reprojection += candidates[i].error[pick];
    }
    const Pose T = union_bundle_pose(chosen);
    const double cost = union_cost(T, chosen);
    *key = choice == UnionChoice::kReprojection
               ? std::pair{bundle_reprojection(T, candidates), cost}
               : std::pair{cost, reprojection};
    return T;
  };
  const auto better = [](const std::pair<double, double>& a, const std::pair<double, double>& b) {
    if (std::abs(a.first - b.first) > 1e-12 * (1.0 + b.first)) return a.first < b.first;
    return a.second < b.second;
  };
  BundleUnion out;
  const double inf = std::numeric_limits<double>::infinity();
  std::pair<double, double> best{inf, inf}, alternative{inf, inf};
  unsigned best_mask = 0;
  for (unsigned mask = 0; mask < (1u << n); ++mask) {
    std::pair<double, double> key;
    const Pose T = union_of(mask, &key);
    if (better(key, best)) {
      best = key;
      out.T_cam_bundle = T;
      best_mask = mask;
    }
  }
  out.alternative = out.T_cam_bundle;
  for (unsigned mask = 0; mask < (1u << n); ++mask) {
    if (((mask ^ best_mask) & 1u) == 0u) continue;  // the first tag's other solution
    std::pair<double, double> key;
    const Pose T = union_of(mask, &key);
    if (better(key, alternative)) {
      alternative = key;
      out.alternative = T;
    }
  }
  out.cost = choice == UnionChoice::kReprojection ? best.second : best.first;
  out.alternative_cost =
      choice == UnionChoice::kReprojection ? alternative.second : alternative.first;
  return out;
}

Pose body_pose_from_camera(const Pose& T_world_bundle, const Pose& T_cam_bundle,
                           const Pose& T_cam_body) {
  return T_world_bundle * T_cam_bundle.inverse() * T_cam_body;
}

Pose average_stereo_poses(const Pose& from_left, const Pose& from_right) {
  return Pose(0.5 * (from_left.p + from_right.p), slerp(from_left.q, from_right.q, 0.5));
}

std::optional<StereoTagScale> stereo_tag_scale(const std::vector<TagObservation>& observations,
                                               std::size_t bundle, const TagMap& map,
                                               const Pose& T_right_left, double focal_px,
                                               double min_disparity_px) {
  // Depth at which the baseline gives min_disparity_px: nearer corners count.
  const double baseline_m = T_right_left.p.norm();
  if (!(baseline_m > 0.0) || !(focal_px > 0.0) || !(min_disparity_px > 0.0)) return std::nullopt;
  StereoTriangulationLimits limits;
  limits.min_depth_m = 1e-3;
  limits.max_depth_m = focal_px * baseline_m / min_disparity_px;
  std::vector<double> ratios;
  for (const TagObservation& l : observations) {
    if (l.camera != 0 || l.bundle != bundle) continue;
    const auto r = std::find_if(observations.begin(), observations.end(), [&](const auto& o) {
      return o.camera == 1 && o.bundle == l.bundle && o.tag == l.tag;
    });
    if (r == observations.end()) continue;
    // The mean depth of the corners by stereo against the mean depth the
    // mapped size gives: a monocular depth scales with the size. (Edge
    // lengths between triangulated corners would not do: the depth noise
    // along each ray dwarfs a small far tag's edge.)
    const double size_m = map.bundles[bundle].tags[l.tag].size_m;
    const PlanarTagPose planar = estimate_tag_pose(l, size_m);
    double stereo_depth = 0.0, mapped_depth = 0.0;
    bool all = true;
    for (std::size_t k = 0; k < 4 && all; ++k) {
      const auto p = triangulate_stereo(l.normalized[k], r->normalized[k], T_right_left, limits);
      all = p.has_value();
      if (!all) break;
      stereo_depth += p->z();
      mapped_depth += (planar.T_cam_tag * tag_corner(size_m, k)).z();
    }
    if (all && mapped_depth > 0.0) ratios.push_back(stereo_depth / mapped_depth);
  }
  if (ratios.empty()) return std::nullopt;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return StereoTagScale{ratios[ratios.size() / 2], static_cast<int>(ratios.size())};
}

}  // namespace fmc
