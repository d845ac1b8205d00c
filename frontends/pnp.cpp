#include "frontends/pnp.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "core/error.hpp"
#include "frontends/tag_pose.hpp"

namespace fmc {

std::optional<PnpResult> solve_pnp_ransac(const std::vector<Eigen::Vector3d>& points_world,
                                          const std::vector<Eigen::Vector2d>& normalized,
                                          double threshold_normalized, unsigned long long seed) {
  if (points_world.size() != normalized.size())
    throw Error("pnp: " + std::to_string(points_world.size()) + " points but " +
                std::to_string(normalized.size()) + " observations");
  if (points_world.size() < 6) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (std::size_t i = 0; i < points_world.size(); ++i) {
    object.emplace_back(points_world[i].x(), points_world[i].y(), points_world[i].z());
    image.emplace_back(normalized[i].x(), normalized[i].y());
  }
  cv::theRNG().state = seed;  // RANSAC's sampling: deterministic per seed
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const bool ok = cv::solvePnPRansac(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec,
                                     tvec, false, 200, static_cast<float>(threshold_normalized),
                                     0.999, inliers, cv::SOLVEPNP_EPNP);
  if (!ok || inliers.size() < 6) return std::nullopt;
  // Refine on the inliers.
  std::vector<cv::Point3d> in_object;
  std::vector<cv::Point2d> in_image;
  for (const int i : inliers) {
    in_object.push_back(object[static_cast<std::size_t>(i)]);
    in_image.push_back(image[static_cast<std::size_t>(i)]);
  }
  cv::solvePnPRefineLM(in_object, in_image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec);
  PnpResult out;
  out.T_cam_world = pose_from_rvec_tvec(rvec, tvec);
  out.inliers = inliers;
  return out;
}

}  // namespace fmc
