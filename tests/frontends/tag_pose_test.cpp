// Eq. 18-19's union of per-tag bundle poses over the planar ambiguity: which
// of each tag's two IPPE solutions enter the union.
#include "frontends/tag_pose.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace fmc
