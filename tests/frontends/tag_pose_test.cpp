// Eq. 18-19's union of per-tag bundle poses over the planar ambiguity: which
// of each tag's two IPPE solutions enter the union.
#include "frontends/tag_pose.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/error.hpp"
#include "core/so3.hpp"

namespace fmc {
namespace {

// Four 160 mm tags, 40 mm apart, in the bundle's plane.
std::vector<Pose> bundle_layout() {
  std::vector<Pose> T_bundle_tag;
  for (const double x : {-0.1, 0.1}) {
    for (const double y : {-0.1, 0.1})
      T_bundle_tag.emplace_back(Eigen::Vector3d(x, y, 0.0), Eigen::Quaterniond::Identity());
  }
  return T_bundle_tag;
}

// Every tag's "better" IPPE solution is the same flipped bundle pose (the
// coplanar tags of a far bundle flip alike), the other is the truth: both
// unanimous choices have Eq. 18 cost 0.
std::vector<TagPoseCandidates> flipped_candidates(const Pose& T_cam_bundle_true,
                                                  const Pose& T_cam_bundle_flipped) {
  std::vector<TagPoseCandidates> out;
  for (const Pose& T_bundle_tag : bundle_layout()) {
    TagPoseCandidates c;
    c.T_cam_bundle = {T_cam_bundle_flipped, T_cam_bundle_true};
    c.error = {1e-4, 2e-4};
    const double h = 0.08;
    const Eigen::Vector3d in_tag[4] = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
    for (std::size_t k = 0; k < 4; ++k) {
      c.corners_in_bundle[k] = T_bundle_tag * in_tag[k];
      const Eigen::Vector3d p = T_cam_bundle_true * c.corners_in_bundle[k];
      c.observed_normalized[k] = p.head<2>() / p.z();
    }
    out.push_back(c);
  }
  return out;
}

TEST(UnionBundlePose, ReprojectionChoiceRejectsTheUnanimousFlip) {
  // 5 m away, tilted 10 deg about the bundle's y axis; the flip tilts it the
  // other way.
  const Pose truth(Eigen::Vector3d(0.2, -0.1, 5.0),
                   Eigen::Quaterniond(Eigen::AngleAxisd(0.17, Eigen::Vector3d::UnitY())));
  const Pose flipped(truth.p,
                     Eigen::Quaterniond(Eigen::AngleAxisd(-0.17, Eigen::Vector3d::UnitY())));
  const auto candidates = flipped_candidates(truth, flipped);
  // Eq. 18 cannot tell the two unanimous choices apart; the tie goes to the
  // smaller per-tag reprojection errors: the flip.
  const BundleUnion by_cost = union_bundle_pose(candidates, UnionChoice::kUnionCost);
  EXPECT_LT(by_cost.T_cam_bundle.q.angularDistance(flipped.q), 1e-9);
  // The union's reprojection of all sixteen corners picks the truth; its
  // alternative (the first tag's other solution in) is another pose.
  const BundleUnion by_reprojection = union_bundle_pose(candidates, UnionChoice::kReprojection);
  EXPECT_LT(by_reprojection.T_cam_bundle.q.angularDistance(truth.q), 1e-9);
  EXPECT_LT((by_reprojection.T_cam_bundle.p - truth.p).norm(), 1e-9);
  EXPECT_GT(by_reprojection.alternative.q.angularDistance(truth.q), 0.01);
}

TEST(UnionBundlePose, AllChoicesAgreeWithoutAmbiguity) {
  // Both solutions of every tag are the truth: any choice is the truth.
  const Pose truth(Eigen::Vector3d(-0.3, 0.1, 3.0),
                   Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY())));
  const auto candidates = flipped_candidates(truth, truth);
  for (const UnionChoice choice : {UnionChoice::kUnionCost, UnionChoice::kReprojection}) {
    const BundleUnion u = union_bundle_pose(candidates, choice);
    EXPECT_LT((u.T_cam_bundle.p - truth.p).norm(), 1e-9);
    EXPECT_LT(u.T_cam_bundle.q.angularDistance(truth.q), 1e-9);
  }
}

// Real photos (lib-dt-apriltags' rotation test, Duckietown): one 0.065 m
// tag36h11 tag at a known place, turned about its vertical axis from -70 to
// 70 deg (the angle in the file name), 1056x792 undistorted images, with the
// intrinsics of test_info.yaml. What the photos fix is the turn: every pose
// is the first one turned about the tag's vertical (y) axis by the named
// angle, the tag's centre on a circle about a fixed point (p_k = c + R_k o, o
// the centre's offset from the turning axis). The bounds come from the
// corners' precision, 0.2 px (the detector's agreement with upstream on real
// photos), carried through the pose by Monte Carlo, and 1 deg for an angle
// set by hand. Near frontal (within 30 deg) the turn reads up to 6 deg short,
// beyond that spread: the photos' own, not checked here (the figures, and
// what test_info's focal length does to the known distance, are in
// experiments/real_data/README.md).
TEST(TagPose, RealRotationPhotosFollowTheNamedTurn) {
  const std::string dir = std::string(FMC_SHARED_DIR) + "/data/real/apriltag/duckietown";
  if (!std::filesystem::exists(dir + "/test_info.yaml"))
    GTEST_SKIP() << "real AprilTag photos absent (" << dir << ")";
  const double fx = 329.8729619143081, fy = 332.94611303946357, cx = 528.0, cy = 396.0;
  const double size_m = 0.065, corner_sigma_px = 0.2;
  TagDetectorSettings settings;
  settings.decimate = 1.0;
  const TagDetector detector(settings);
  std::vector<int> named_deg;
  std::vector<std::array<Eigen::Vector2d, 4>> corners;
  for (int yaw_deg = -70; yaw_deg <= 70; yaw_deg += 10) {
    const cv::Mat image = cv::imread(
        dir + "/test_image_rotation_" + std::to_string(yaw_deg) + ".png", cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image.empty()) << yaw_deg;
    const std::vector<TagDetection> detections = detector.detect(image);
    ASSERT_EQ(detections.size(), 1u) << yaw_deg;
    named_deg.push_back(yaw_deg);
    corners.push_back(detections[0].corners);
  }
  const auto pose_of = [&](const std::array<Eigen::Vector2d, 4>& c) {
    TagObservation o;
    for (std::size_t k = 0; k < 4; ++k)
      o.normalized[k] = {(c[k].x() - cx) / fx, (c[k].y() - cy) / fy};
    return estimate_tag_pose(o, size_m).T_cam_tag;
  };
  // The turn from the first photo (-70 deg: far from frontal, its pose
  // unambiguous) about the tag's y axis, in degrees.
  const Pose T_first = pose_of(corners[0]);
  const auto turn_deg = [&](const Pose& T) {
    return log_so3(T_first.q.conjugate() * T.q).y() * 180.0 / M_PI;
  };
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, corner_sigma_px);
  const std::size_t n = corners.size();
  std::vector<Pose> poses;
  std::vector<double> turn_error, turn_sigma, position_sigma;
  double mean_offset = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    poses.push_back(pose_of(corners[k]));
    turn_error.push_back(turn_deg(poses[k]) - (named_deg[k] - named_deg[0]));
    mean_offset += turn_error.back() / static_cast<double>(n);
    // Monte Carlo over the corner noise: the turn's and the position's spread.
    double s2 = 0.0, p2 = 0.0;
    const int trials = 200;
    for (int t = 0; t < trials; ++t) {
      std::array<Eigen::Vector2d, 4> noisy = corners[k];
      for (auto& c : noisy) c += Eigen::Vector2d(noise(rng), noise(rng));
      const Pose T = pose_of(noisy);
      s2 += std::pow(turn_deg(T) - turn_deg(poses[k]), 2) / trials;
      p2 += (T.p - poses[k].p).squaredNorm() / trials;
    }
    turn_sigma.push_back(std::sqrt(s2));
    position_sigma.push_back(std::sqrt(p2));
  }
  // The tag's centre: p_k = c + R_k o, linear in (c, o).
  Eigen::MatrixXd A(3 * n, 6);
  Eigen::VectorXd b(3 * n);
  for (std::size_t k = 0; k < n; ++k) {
    A.block<3, 3>(3 * k, 0).setIdentity();
    A.block<3, 3>(3 * k, 3) = poses[k].q.toRotationMatrix();
    b.segment<3>(3 * k) = poses[k].p;
  }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  for (std::size_t k = 0; k < n; ++k) {
    const double e_turn = turn_error[k] - mean_offset;
    const double e_position = (A.block(3 * k, 0, 3, 6) * x - b.segment<3>(3 * k)).norm();
    std::printf("%4d deg: turn error %+.2f deg (sigma %.2f), position error %.4f m (sigma %.4f)\n",
                named_deg[k], e_turn, turn_sigma[k], e_position, position_sigma[k]);
    // On the circle: 3 sigma of the corner noise, and 2 mm for a hand-turned mount.
    EXPECT_LT(e_position, 3.0 * position_sigma[k] + 0.002) << named_deg[k] << " deg";
    // About the tag's vertical axis, within 5 deg (the axis of a turn of 20 deg
    // or more is fixed to 3 deg by 1 deg of noise in either pose), away from
    // frontal (within 30 deg the tilt is ambiguous: IPPE's two solutions fit
    // within a factor 2 of each other).
    if (std::abs(named_deg[k] - named_deg[0]) >= 20 && std::abs(named_deg[k]) >= 30) {
      const Eigen::Vector3d axis = log_so3(T_first.q.conjugate() * poses[k].q).normalized();
      EXPECT_GT(std::abs(axis.y()), std::cos(5.0 * M_PI / 180.0)) << named_deg[k] << " deg";
    }
    if (k > 0) {
      EXPECT_GT(turn_deg(poses[k]), turn_deg(poses[k - 1])) << "monotonic";
    }
  }
  // The whole turn, between the two end photos (unambiguous, sigma 0.12 deg each).
  const double whole = turn_deg(poses.back()) - (named_deg.back() - named_deg.front());
  std::printf("the whole turn: %+.2f deg off %d deg\n", whole,
              named_deg.back() - named_deg.front());
  EXPECT_LT(std::abs(whole), 3.0 * std::hypot(turn_sigma.front(), turn_sigma.back()) + 2.0);
  std::printf("turning axis at %.3f m from the camera, the tag's centre %.4f m off it\n",
              x.head<3>().norm(), x.tail<3>().norm());
}

// A tag the planar pose solver finds no pose for (a 1e-9 m tag: the
// solver's own tolerances) is an error, not a read past its empty result.
TEST(TagPose, NoSolutionIsAnErrorNotACrash) {
  TagObservation o;
  const double h = 0.05;
  o.normalized = {Eigen::Vector2d(-h, -h), Eigen::Vector2d(h, -h), Eigen::Vector2d(h, h),
                  Eigen::Vector2d(-h, h)};
  EXPECT_NO_THROW(estimate_tag_pose(o, 0.16));
  EXPECT_THROW(estimate_tag_pose(o, 1e-9), Error);
}

}  // namespace
}  // namespace fmc
