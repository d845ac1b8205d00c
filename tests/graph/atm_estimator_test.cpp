// The ATM on rendered stereo frames: every case gives the pose of the camera
// body, and each awkward input gives a defined, flagged result.
#include "graph/tags/atm_estimator.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "core/calibration.hpp"
#include "factors/registries.hpp"
#include "sim/bridge_renderer.hpp"
#include "sim/lab_scene.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

class Atm : public ::testing::Test {
 protected:
  void SetUp() override {
    chain_ =
        read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
    world_ = make_bridge_world(BridgeWorldConfig{});
    renderer_ = std::make_unique<BridgeRenderer>(world_, RenderSettings{});
  }

  // The body (IMU frame, cameras looking along its z) `distance` m in front of
  // pier 1's bundle, turned by `angle` rad about the bundle's vertical.
  Pose body_facing_bundle(double distance, double angle) const {
    const TagBundle& bundle = world_.true_tags.bundles[1];
    const Eigen::Matrix3d R_wb = bundle.T_world_bundle.q.toRotationMatrix();
    const Eigen::Vector3d up = R_wb.col(1);
    const Eigen::Vector3d towards = Eigen::AngleAxisd(angle, up) * R_wb.col(2);
    const Eigen::Vector3d z = -towards, x = (-up).cross(z).normalized();
    Eigen::Matrix3d R;
    R << x, z.cross(x), z;
    // Centre the rig (halfway between the cameras) on the bundle's axis.
    const Pose T_world_rig(bundle.T_world_bundle.p + distance * towards, Eigen::Quaterniond(R));
    const Eigen::Vector3d rig_in_body =
        -0.5 * (chain_.cameras[0].T_cam_imu.inverse().p + chain_.cameras[1].T_cam_imu.inverse().p);
    return T_world_rig * Pose(rig_in_body, Eigen::Quaterniond::Identity());
  }

  StereoFrame render(const Pose& T_world_body, unsigned long long seed) const {
    StereoFrame f;
    f.t = 1000;
    f.left = renderer_->render(CameraModel(chain_.cameras[0]),
                               T_world_body * chain_.cameras[0].T_cam_imu.inverse(), 0.0, seed);
    f.right =
        renderer_->render(CameraModel(chain_.cameras[1]),
                          T_world_body * chain_.cameras[1].T_cam_imu.inverse(), 0.0, seed + 1);
    return f;
  }

  AtmEstimator estimator(AtmCase c, const TagMap* map = nullptr) const {
    AtmSettings s;
    s.estimator = c;
    return AtmEstimator(s, chain_, map ? *map : world_.true_tags);
  }

  CameraChain chain_;
  BridgeWorld world_;
  std::unique_ptr<BridgeRenderer> renderer_;
};

TEST_F(Atm, EveryCaseLocatesTheBodyAtTwoMetres) {
  const Pose truth = body_facing_bundle(2.0, 0.4);
  const StereoFrame frame = render(truth, 5);
  for (const AtmCase c :
       {AtmCase::kSingleTag, AtmCase::kBundleMono, AtmCase::kBundleStereo, AtmCase::kJoint}) {
    const AtmMeasurement m = estimator(c).process(frame);
    ASSERT_EQ(m.verdict, AtmVerdict::kAccepted) << to_string(c) << ": " << to_string(m.verdict);
    const double error = (m.T_world_body.p - truth.p).norm();
    std::printf("%-13s tags %d corners %d error %.4f m\n", to_string(c), m.tags_used,
                m.corners_used, error);
    // Corner noise ~0.2 px at ~200 px per tag edge: millimetres to centimetres.
    // One 160 mm tag spans ~35 px here: ~0.2 px corner noise is ~1 cm of depth
    // per tag; the bundle, the stereo pair and the joint solve each do better.
    const double limit = c == AtmCase::kSingleTag      ? 0.08
                         : c == AtmCase::kBundleMono   ? 0.05
                         : c == AtmCase::kBundleStereo ? 0.04
                                                       : 0.02;
    EXPECT_LT(error, limit) << to_string(c);
    EXPECT_LT(boxminus(m.T_world_body, truth).tail<3>().norm(), 0.02) << to_string(c);
  }
  const AtmMeasurement joint = estimator(AtmCase::kJoint).process(frame);
  EXPECT_EQ(joint.tags_used, 8);
  EXPECT_EQ(joint.corners_used, 32);
  EXPECT_EQ(joint.cameras_used, 2);
  ASSERT_TRUE(joint.has_covariance);
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(joint.covariance);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
  // The covariance is the size of the error: position sigma millimetres.
  const double sigma = std::sqrt(joint.covariance.topLeftCorner<3, 3>().trace());
  EXPECT_GT(sigma, 1e-4);
  EXPECT_LT(sigma, 0.03);
  EXPECT_LT(joint.rms_px, 0.6);
  EXPECT_GT(joint.ambiguity_ratio, 1.5);
}

// The fix's covariance in the absolute_pose tangent: the rotation block turned
// from world into body axes, the position block as is.
TEST_F(Atm, FixCovarianceIsInTheAbsolutePoseTangent) {
  AtmMeasurement m;
  m.T_world_body =
      Pose(Eigen::Vector3d(1, 2, 3),
           Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0.5).normalized())));
  Matrix6d A = Matrix6d::Random();
  m.covariance = A * A.transpose();
  const Matrix6d C = atm_fix_covariance(m);
  const Eigen::Matrix3d R = m.T_world_body.q.toRotationMatrix();
  EXPECT_LT((C.topLeftCorner<3, 3>() - m.covariance.topLeftCorner<3, 3>()).norm(), 1e-12);
  EXPECT_LT(
      (C.bottomRightCorner<3, 3>() - R.transpose() * m.covariance.bottomRightCorner<3, 3>() * R)
          .norm(),
      1e-12);
  // A small world-frame rotation of the pose is that body-frame rotation.
  const Eigen::Vector3d theta_world(0.01, -0.02, 0.015);
  const Eigen::Quaterniond q_moved =
      Eigen::Quaterniond(Eigen::AngleAxisd(theta_world.norm(), theta_world.normalized())) *
      m.T_world_body.q;
  const Eigen::Vector3d theta_body = 2.0 * (m.T_world_body.q.conjugate() * q_moved).vec();
  EXPECT_LT((theta_body - R.transpose() * theta_world).norm(), 1e-6);
  const auto v = atm_fix_values(m);
  ASSERT_EQ(v.size(), 7u);
  EXPECT_EQ(v[6], m.T_world_body.q.w());
}

TEST_F(Atm, TagsMissingFromTheMapAreCountedAndIgnored) {
  TagMap map = world_.true_tags;
  auto& tags = map.bundles[1].tags;
  tags.erase(tags.begin());  // one of the four ids is no longer mapped
  const Pose truth = body_facing_bundle(2.0, 0.4);
  const AtmMeasurement m = estimator(AtmCase::kBundleStereo, &map).process(render(truth, 9));
  EXPECT_EQ(m.unknown_ids, 2);  // once per camera
  EXPECT_EQ(m.tags_used, 6);
  ASSERT_TRUE(m.accepted()) << to_string(m.verdict);
  EXPECT_LT((m.T_world_body.p - truth.p).norm(), 0.03);
}

TEST_F(Atm, PartOfTheBundleOrOneCameraOnly) {
  const Pose truth = body_facing_bundle(2.5, 0.3);
  const StereoFrame frame = render(truth, 11);
  TagDetector detector{TagDetectorSettings{}};
  const auto left = detector.detect(frame.left), right = detector.detect(frame.right);
  ASSERT_EQ(left.size(), 4u);
  ASSERT_EQ(right.size(), 4u);
  for (std::size_t keep = 1; keep <= 3; ++keep) {
    const std::vector<TagDetection> l(left.begin(), left.begin() + static_cast<long>(keep));
    const std::vector<TagDetection> r(right.begin(), right.begin() + static_cast<long>(keep));
    for (const AtmCase c : {AtmCase::kBundleStereo, AtmCase::kJoint}) {
      const AtmMeasurement m = estimator(c).estimate(1, l, r);
      // A defined verdict; an accepted fix is a right one.
      ASSERT_TRUE(m.verdict == AtmVerdict::kAccepted || m.verdict == AtmVerdict::kAmbiguous ||
                  m.verdict == AtmVerdict::kGateRejected)
          << to_string(c) << " " << keep << " tags: " << to_string(m.verdict);
      if (m.accepted()) {
        EXPECT_LT((m.T_world_body.p - truth.p).norm(), 0.1) << keep;
      }
      EXPECT_EQ(m.tags_used, static_cast<int>(2 * keep));
    }
  }
  // The bundle in the left image only.
  const AtmMeasurement stereo = estimator(AtmCase::kBundleStereo).estimate(1, left, {});
  EXPECT_EQ(stereo.verdict, AtmVerdict::kSingleCamera);
  const AtmMeasurement joint = estimator(AtmCase::kJoint).estimate(1, left, {});
  EXPECT_EQ(joint.cameras_used, 1);
  ASSERT_TRUE(joint.accepted()) << to_string(joint.verdict);
  EXPECT_LT((joint.T_world_body.p - truth.p).norm(), 0.05);
  // Nothing mapped in view.
  EXPECT_EQ(estimator(AtmCase::kJoint).estimate(1, {}, {}).verdict, AtmVerdict::kNoTags);
}

TEST_F(Atm, StereoGateRejectsDisagreeingCameras) {
  CameraChain wrong = chain_;  // the right camera's extrinsic off by 0.2 m
  wrong.cameras[1].T_cam_imu.p.x() += 0.2;
  AtmSettings s;
  const AtmEstimator atm(s, wrong, world_.true_tags);
  const AtmMeasurement m = atm.process(render(body_facing_bundle(2.0, 0.4), 3));
  EXPECT_EQ(m.verdict, AtmVerdict::kGateRejected);
  EXPECT_NEAR(m.stereo_difference_m, 0.2, 0.05);
}

// A tag size in the wrong unit (0.016 for 0.16 m) scales every monocular pose
// along its rays while left and right still agree within the 9.5 cm baseline;
// the stereo pair measures the tags' edges without the size: 10x the map's.
TEST_F(Atm, TagSizesInTheWrongUnitAreRefusedByTheStereoScale) {
  TagMap wrong_unit = world_.true_tags;
  for (auto& bundle : wrong_unit.bundles)
    for (auto& tag : bundle.tags) tag.size_m *= 0.1;
  for (const double distance : {2.0, 3.0}) {
    const StereoFrame frame = render(body_facing_bundle(distance, 0.3), 11);
    for (const AtmCase c : {AtmCase::kBundleStereo, AtmCase::kJoint}) {
      const AtmMeasurement right = estimator(c).process(frame);
      EXPECT_EQ(right.verdict, AtmVerdict::kAccepted) << to_string(c) << " at " << distance;
      // Edge length from stereo depth: 20 px of disparity at 2 m, 13 px at 3 m,
      // ~0.2 px of corner noise: within 2-3 %.
      EXPECT_NEAR(right.stereo_scale, 1.0, 0.1) << to_string(c) << " at " << distance;
      const AtmMeasurement m = estimator(c, &wrong_unit).process(frame);
      EXPECT_EQ(m.verdict, AtmVerdict::kScaleMismatch) << to_string(c) << " at " << distance;
      EXPECT_NEAR(m.stereo_scale, 10.0, 1.0) << to_string(c) << " at " << distance;
      EXPECT_FALSE(m.accepted());
    }
  }
  // Beyond the baseline's reach (20 px at 2 m, under the 30 px asked) there is
  // no stereo size, so no verdict from it.
  AtmSettings s;
  s.stereo_scale_min_disparity_px = 30.0;
  const AtmMeasurement far =
      AtmEstimator(s, chain_, wrong_unit).process(render(body_facing_bundle(2.0, 0.3), 11));
  EXPECT_NE(far.verdict, AtmVerdict::kScaleMismatch);
  EXPECT_EQ(far.stereo_scale, 0.0);
}

// Face-on at 5 m one tag's two planar solutions fit almost equally (Sec. 3.3)
// and its 14 px leave metres of uncertainty: one tag in one camera is refused
// (too_few_tags) by default; with min_tag_views 1, whatever comes out is
// flagged (ambiguous or uncertain) or right.
TEST_F(Atm, FaceOnSingleTagIsFlaggedOrRight) {
  const Pose truth = body_facing_bundle(5.0, 0.0);
  TagDetector detector{TagDetectorSettings{}};
  int flagged = 0;
  for (unsigned long long seed = 1; seed <= 6; ++seed) {
    const StereoFrame frame = render(truth, 100 * seed);
    auto left = detector.detect(frame.left);
    ASSERT_FALSE(left.empty());
    left.resize(1);
    EXPECT_EQ(estimator(AtmCase::kJoint).estimate(1, left, {}).verdict, AtmVerdict::kTooFewTags);
    AtmSettings one_view;
    one_view.estimator = AtmCase::kJoint;
    one_view.min_tag_views = 1;
    const AtmMeasurement m = AtmEstimator(one_view, chain_, world_.true_tags).estimate(1, left, {});
    ASSERT_TRUE(m.verdict == AtmVerdict::kAccepted || m.verdict == AtmVerdict::kAmbiguous ||
                m.verdict == AtmVerdict::kUncertain)
        << to_string(m.verdict);
    EXPECT_GT(m.ambiguity_ratio, 0.0);
    if (m.accepted()) {
      EXPECT_LT((m.T_world_body.p - truth.p).norm(), 0.15) << "seed " << seed;
    } else {
      ++flagged;
    }
  }
  std::printf("face-on single tag at 5 m: %d of 6 flagged\n", flagged);
}

TEST_F(Atm, BadInputIsAClearError) {
  const std::string message =
      test::error_of([] { read_atm_settings(ConfigNode::parse("estimator: union\n", "p.yaml")); });
  EXPECT_NE(message.find("p.yaml:1: estimator: unknown estimator 'union'"), std::string::npos)
      << message;
  const std::string photometric = test::error_of(
      [] { read_atm_settings(ConfigNode::parse("photometric:\n  huber_dn: -2\n", "p.yaml")); });
  const std::string views =
      test::error_of([] { read_atm_settings(ConfigNode::parse("min_tag_views: 0\n", "p.yaml")); });
  EXPECT_NE(views.find("p.yaml:1: min_tag_views: must be at least 1"), std::string::npos) << views;
  const std::string choice = test::error_of(
      [] { read_atm_settings(ConfigNode::parse("union_choice: best\n", "p.yaml")); });
  EXPECT_NE(choice.find("p.yaml:1: union_choice: unknown choice 'best' (valid: union_cost, "
                        "reprojection)"),
            std::string::npos)
      << choice;
  EXPECT_NE(photometric.find("p.yaml:2: photometric.huber_dn: must be positive"), std::string::npos)
      << photometric;
  StereoFrame small;
  small.left = cv::Mat(240, 424, CV_8UC1, cv::Scalar(0));
  small.right = small.left;
  const std::string size = test::error_of([&] { estimator(AtmCase::kJoint).process(small); });
  EXPECT_NE(size.find("cam0 image is 424x240, the calibration says 848x480"), std::string::npos)
      << size;
}

}  // namespace
}  // namespace fmc

namespace fmc {
namespace {

// The lab of Sec. 4.1 at 5 m and 30 deg (cloudy, as the lab experiment): the
// bundle's tags are 13 px wide, where libapriltag's corners are biased by
// 0.2-0.4 px (outwards, mostly). Over frames with fresh noise the corner
// solve keeps that bias; the photometric refinement fits every pixel of the
// tags through their printed pattern and must remove most of it.
TEST(AtmPhotometric, RemovesMostOfTheCornerBiasOnSmallTags) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  const LabSceneConfig scene;
  const BridgeWorld world = make_lab_world(scene);
  RenderSettings render;
  render.lighting = "cloudy";
  render.tag_samples = 12;  // as the lab: tag edges to 1/24 px
  const BridgeRenderer renderer(world, render);
  const Eigen::Vector3d rig_in_body =
      0.5 * (chain.cameras[0].T_cam_imu.inverse().p + chain.cameras[1].T_cam_imu.inverse().p);
  const Pose truth = lab_station(scene, 5.0, 30.0 * M_PI / 180.0, rig_in_body);
  AtmSettings settings;
  settings.estimator = AtmCase::kJoint;
  settings.detector.decimate = 1.0;
  settings.detector.refine_edges = true;
  const AtmEstimator photometric(settings, chain, world.mapped_tags);
  settings.photometric.enabled = false;
  const AtmEstimator corners(settings, chain, world.mapped_tags);
  cv::Mat radiance[2];
  for (int c = 0; c < 2; ++c)
    radiance[c] = renderer.render_radiance(
        CameraModel(chain.cameras[static_cast<std::size_t>(c)]),
        truth * chain.cameras[static_cast<std::size_t>(c)].T_cam_imu.inverse(), 0.0);
  Eigen::Vector3d sum_corners = Eigen::Vector3d::Zero(), sum_photometric = Eigen::Vector3d::Zero();
  double sigma = 0.0;
  int n = 0;
  for (int f = 0; f < 12; ++f) {
    StereoFrame frame;
    frame.t = f;
    frame.left = renderer.expose(radiance[0], 1000 + 2 * f);
    frame.right = renderer.expose(radiance[1], 1001 + 2 * f);
    const AtmMeasurement c = corners.process(frame);
    const AtmMeasurement p = photometric.process(frame);
    if (!c.accepted() || !p.accepted()) continue;
    EXPECT_FALSE(c.photometric);
    EXPECT_TRUE(p.photometric);
    EXPECT_GT(p.pixels_used, 8 * 60);  // 8 tag views of ~13 x 13 px, border margin excluded
    sum_corners += c.T_world_body.p - truth.p;
    sum_photometric += p.T_world_body.p - truth.p;
    sigma += p.position_sigma_m;
    ++n;
  }
  ASSERT_GE(n, 8);
  const double corner_error = (sum_corners / n).norm(),
               photometric_error = (sum_photometric / n).norm();
  std::printf(
      "5 m, 30 deg, %d frames: mean position error corners %.4f m, photometric %.4f m "
      "(reported sigma %.4f m)\n",
      n, corner_error, photometric_error, sigma / n);
  // Measured: corners 0.033 m, photometric 0.003 m. The mean of 12 frames
  // has a noise of ~sigma / sqrt(12) = 1 mm; what remains is the renderer's
  // own edge quantisation (12 x 12 point samples per tag pixel: an edge to
  // 1/24 px, ~2 mm at 5 m), so 1 cm is three times what the physics allows.
  EXPECT_LT(photometric_error, 0.25 * corner_error);
  EXPECT_LT(photometric_error, 0.01);
  // The reported sigma is the per-frame spread's order (not a tenth of it).
  EXPECT_GT(sigma / n, 0.001);
}

TEST(AtmPhotometric, WithoutImagesCaseFourIsTheCornerSolve) {
  const CameraChain chain =
      read_camchain_file(std::string(FMC_SOURCE_DIR) + "/configs/sensors/d455_camchain.yaml");
  const BridgeWorld world = make_lab_world(LabSceneConfig{});
  const BridgeRenderer renderer(world, RenderSettings{});
  const Eigen::Vector3d rig_in_body =
      0.5 * (chain.cameras[0].T_cam_imu.inverse().p + chain.cameras[1].T_cam_imu.inverse().p);
  const Pose truth = lab_station(LabSceneConfig{}, 2.0, 0.5, rig_in_body);
  AtmSettings settings;
  settings.estimator = AtmCase::kJoint;
  const AtmEstimator atm(settings, chain, world.mapped_tags);
  std::vector<TagDetection> detections[2];
  cv::Mat images[2];
  const TagDetector detector(settings.detector);
  for (int c = 0; c < 2; ++c) {
    images[c] = renderer.render(
        CameraModel(chain.cameras[static_cast<std::size_t>(c)]),
        truth * chain.cameras[static_cast<std::size_t>(c)].T_cam_imu.inverse(), 0.0, 40 + c);
    detections[c] = detector.detect(images[c]);
  }
  const AtmMeasurement without = atm.estimate(0, detections[0], detections[1]);
  const AtmMeasurement with = atm.estimate(0, detections[0], detections[1], &images[0], &images[1]);
  ASSERT_TRUE(without.accepted());
  ASSERT_TRUE(with.accepted());
  EXPECT_FALSE(without.photometric);
  EXPECT_TRUE(with.photometric);
  // At 2 m both are within centimetres of the truth and of each other.
  EXPECT_LT((without.T_world_body.p - truth.p).norm(), 0.03);
  EXPECT_LT((with.T_world_body.p - truth.p).norm(), 0.03);
}

// atm.photometric.factor names a registered type that fits the refiner.
TEST(AtmPhotometric, ThePixelFactorIsARegisteredTypeThatFits) {
  const auto registries = make_registries();
  const auto type_of = [&](const std::string& name) {
    return photometric_factor_type(*registries,
                                   ConfigNode::parse("factor: " + name, "atm.yaml")["factor"]);
  };
  EXPECT_EQ(type_of("tag_photometric_patch")->state_kinds(),
            (std::vector<StateKind>{StateKind::kPose, StateKind::kTagResponse}));
  EXPECT_EQ(test::error_of([&] { type_of("bundle_tag"); }),
            "atm.yaml:1: factor: factor type 'bundle_tag' cannot be the photometric "
            "refinement's factor: it must tie a pose and a tag_response and take the "
            "tag_photometric_patch measurement");
}

}  // namespace
}  // namespace fmc
