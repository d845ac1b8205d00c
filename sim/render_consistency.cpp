#include "sim/render_consistency.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace fmc {

std::vector<Eigen::Vector2d> turned_view_corner_offsets(const BridgeRenderer& renderer,
                                                        const CameraModel& camera,
                                                        const Pose& T_world_cam, double t_s,
                                                        double rad, unsigned long long noise_seed) {
  const Pose T_world_turned =
      T_world_cam * Pose(Eigen::Vector3d::Zero(),
                         Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitY())));
  const cv::Mat a = renderer.render(camera, T_world_cam, t_s, noise_seed);
  const cv::Mat b = renderer.render(camera, T_world_turned, t_s, noise_seed + 1);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(a, corners, 300, 0.01, 15);
  constexpr double kBorder = 15.0;
  std::vector<Eigen::Vector2d> offsets;
  for (const cv::Point2f& c : corners) {
    const Eigen::Vector3d ray = T_world_cam.q * camera.ray({c.x, c.y});
    const auto d = renderer.distance_along(T_world_cam.p, ray);
    if (!d) continue;
    const auto q = camera.project(T_world_turned.inverse() * (T_world_cam.p + *d * ray));
    if (!q || q->x() < kBorder || q->y() < kBorder || q->x() > a.cols - kBorder ||
        q->y() > a.rows - kBorder)
      continue;
    std::vector<cv::Point2f> from{c},
        to{cv::Point2f(static_cast<float>(q->x()), static_cast<float>(q->y()))};
    std::vector<unsigned char> status;
    cv::calcOpticalFlowPyrLK(
        a, b, from, to, status, cv::noArray(), cv::Size(21, 21), 0,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 0.001),
        cv::OPTFLOW_USE_INITIAL_FLOW);
    if (status[0]) offsets.emplace_back(to[0].x - q->x(), to[0].y - q->y());
  }
  return offsets;
}

}  // namespace fmc
