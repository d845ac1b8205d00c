// The fault injector (sim/fault_injection.hpp) on a synthetic stream: each
// fault acts inside its window only, draws from the plan's seed, keeps the
// stream in stamp order (but for the deliberate reordering), and the tag
// faults change the map as the world's fault would look to the pipeline.
#include "sim/fault_injection.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgproc.hpp>

#include "core/config.hpp"
#include "sim/bridge_world.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/synthetic_stream.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

using test::kEpoch;
using test::kFramePeriod;
using test::SyntheticStream;

FaultPlan plan_of(const std::string& yaml, unsigned long long seed = 1) {
  return read_fault_plan(ConfigNode::parse(yaml, "faults.yaml"), seed);
}

std::vector<SensorEvent> drain(SensorStream& stream) {
  std::vector<SensorEvent> out;
  while (auto e = stream.next()) out.push_back(std::move(*e));
  return out;
}

std::vector<SensorEvent> inject(const std::string& yaml, double seconds = 6.0,
                                unsigned long long seed = 1, FaultCounts* counts = nullptr) {
  FaultInjectingStream stream(std::make_unique<SyntheticStream>(seconds), plan_of(yaml, seed),
                              FaultScene{});
  std::vector<SensorEvent> out = drain(stream);
  if (counts != nullptr) *counts = stream.counts();
  return out;
}

double seconds_of(TimeNs t) { return 1e-9 * static_cast<double>(t - kEpoch); }

std::vector<TimeNs> frame_stamps(const std::vector<SensorEvent>& events) {
  std::vector<TimeNs> out;
  for (const SensorEvent& e : events)
    if (e.kind == SensorEvent::Kind::kStereo) out.push_back(e.stereo.t);
  return out;
}

TEST(FaultPlan, IsReadWithOneLineErrorsNamingTheKey) {
  const FaultPlan plan = plan_of(
      "- {type: frame_drops, start_s: 1, duration_s: 2, probability: 0.5}\n"
      "- {type: moved_bundle, bundle: pier1, offset_m: [0.3, 0, 0]}\n");
  ASSERT_EQ(plan.faults.size(), 2u);
  EXPECT_EQ(plan.faults[0].type, FaultType::kFrameDrops);
  EXPECT_DOUBLE_EQ(plan.faults[0].probability, 0.5);
  EXPECT_EQ(plan.faults[1].offset_m, Eigen::Vector3d(0.3, 0, 0));
  EXPECT_TRUE(plan.has_stream_faults());
  EXPECT_EQ(describe(plan.faults[0]), "frame_drops 1-3 s, probability 0.5");

  const std::string unknown = test::error_of([] { plan_of("- {type: lens_cap, start_s: 1}"); });
  EXPECT_NE(unknown.find("faults.yaml"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("unknown fault type 'lens_cap'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("frame_drops"), std::string::npos) << unknown;  // lists the known ones
  const std::string range = test::error_of(
      [] { plan_of("- {type: frame_drops, start_s: 1, duration_s: 2, probability: 1.5}"); });
  EXPECT_NE(range.find("probability"), std::string::npos) << range;
  const std::string missing = test::error_of([] { plan_of("- {type: blackout, start_s: 1}"); });
  EXPECT_NE(missing.find("duration_s"), std::string::npos) << missing;
  // A map fault holds for the whole run: no window.
  const std::string window =
      test::error_of([] { plan_of("- {type: unmapped_tag, tag: 3, start_s: 1}"); });
  EXPECT_NE(window.find("start_s"), std::string::npos) << window;
  const std::string zero =
      test::error_of([] { plan_of("- {type: imu_gap, start_s: 1, duration_s: 0}"); });
  EXPECT_NE(zero.find("duration_s"), std::string::npos) << zero;
  EXPECT_NE(test::error_of([] { plan_of("{type: imu_gap}"); }).find("list"), std::string::npos);
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = test::temp_path(name);
  std::ofstream(path) << text;
  return path;
}

TEST(FaultPlan, AFileWithoutASeedDrawsFromTheRunsSeed) {
  const std::string own = write_file(
      "faults_own_seed.yaml", "seed: 3\nfaults: [{type: imu_gap, start_s: 1, duration_s: 1}]\n");
  const std::string none =
      write_file("faults_no_seed.yaml", "faults: [{type: imu_gap, start_s: 1, duration_s: 1}]\n");
  EXPECT_EQ(read_fault_plan_file(own, 7).seed, 3u);
  EXPECT_EQ(read_fault_plan_file(none, 7).seed, 7u);
  const std::string no_list = write_file("faults_empty.yaml", "seed: 2\n");
  EXPECT_NE(test::error_of([&] { read_fault_plan_file(no_list); }).find("no faults: list"),
            std::string::npos);
}

TEST(FaultInjectingStream, DropsFramesInsideTheWindowOnly) {
  FaultCounts counts;
  const auto events =
      inject("- {type: frame_drops, start_s: 2, duration_s: 1, probability: 1}", 6.0, 1, &counts);
  const auto stamps = frame_stamps(events);
  std::size_t imu = 0;
  for (const SensorEvent& e : events) imu += e.kind == SensorEvent::Kind::kImu;
  EXPECT_EQ(imu, 1200u);  // untouched
  // Frames at 2.0 <= t < 3.0 s: k = 60 .. 89 (t = k / 30 s).
  EXPECT_EQ(stamps.size(), 180u - 30u);
  EXPECT_EQ(counts.frames_dropped, 30);
  for (const TimeNs t : stamps) EXPECT_FALSE(seconds_of(t) >= 2.0 && seconds_of(t) < 3.0);
}

TEST(FaultInjectingStream, TheSameSeedGivesTheSameFaultsAnotherSeedOthers) {
  const std::string yaml = "- {type: frame_drops, start_s: 0, duration_s: 6, probability: 0.3}";
  const auto a = frame_stamps(inject(yaml, 6.0, 5));
  const auto b = frame_stamps(inject(yaml, 6.0, 5));
  const auto c = frame_stamps(inject(yaml, 6.0, 6));
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // About 30 % of 180 dropped: binomial sigma sqrt(180 * 0.3 * 0.7) = 6.1, 4 sigma.
  EXPECT_NEAR(static_cast<double>(180 - a.size()), 54.0, 25.0);
}

TEST(FaultInjectingStream, DuplicatesRepeatAStampAndReorderingSwapsNeighbours) {
  FaultCounts counts;
  const auto events = inject(
      "- {type: duplicate_frames, start_s: 1, duration_s: 2, probability: 0.2}\n"
      "- {type: out_of_order_frames, start_s: 3, duration_s: 2, probability: 0.2}\n",
      6.0, 2, &counts);
  const auto stamps = frame_stamps(events);
  EXPECT_GT(counts.frames_duplicated, 0);
  EXPECT_GT(counts.frames_reordered, 0);
  EXPECT_EQ(stamps.size(), 180u + static_cast<std::size_t>(counts.frames_duplicated));
  long repeated = 0, backwards = 0;
  for (std::size_t i = 1; i < stamps.size(); ++i) {
    repeated += stamps[i] == stamps[i - 1];
    backwards += stamps[i] < stamps[i - 1];
  }
  EXPECT_EQ(repeated, counts.frames_duplicated);
  EXPECT_EQ(backwards, counts.frames_reordered);
  // Every frame delivered: the set of stamps is the clean stream's.
  std::vector<TimeNs> unique = stamps;
  std::sort(unique.begin(), unique.end());
  unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
  EXPECT_EQ(unique.size(), 180u);
}

TEST(FaultInjectingStream, TimeOffsetAndJitterKeepTheStreamInStampOrder) {
  FaultCounts counts;
  const auto events = inject(
      "- {type: time_offset, start_s: 1, duration_s: 2, offset_s: 0.012}\n"
      "- {type: time_jitter, start_s: 3, duration_s: 2, sigma_s: 0.004}\n",
      6.0, 3, &counts);
  EXPECT_EQ(counts.frames_retimed, 120);
  for (std::size_t i = 1; i < events.size(); ++i)
    ASSERT_LE(events[i - 1].t(), events[i].t()) << "event " << i;
  const auto stamps = frame_stamps(events);
  ASSERT_EQ(stamps.size(), 180u);
  int moved = 0;
  for (std::size_t k = 0; k < stamps.size(); ++k) {
    const TimeNs clean = kEpoch + static_cast<TimeNs>(k) * kFramePeriod;
    const double s = seconds_of(clean);
    const double shift = 1e-9 * static_cast<double>(stamps[k] - clean);
    if (s >= 1.0 && s < 3.0) {
      EXPECT_NEAR(shift, 0.012, 1e-9);
    } else if (s >= 3.0 && s < 5.0) {
      EXPECT_LE(std::abs(shift), 3 * 0.004 + 1e-9);  // cut at 3 sigma
      moved += shift != 0.0;
    } else {
      EXPECT_EQ(shift, 0.0);
    }
  }
  EXPECT_GT(moved, 50);
}

TEST(FaultInjectingStream, ImuGapSpikesAndSaturation) {
  FaultCounts counts;
  const auto events = inject(
      "- {type: imu_gap, start_s: 1, duration_s: 0.5}\n"
      "- {type: imu_spikes, start_s: 2, duration_s: 1, probability: 0.1, accel_mps2: 40, "
      "gyro_radps: 4}\n"
      "- {type: imu_saturation, start_s: 4, duration_s: 1, accel_mps2: 8, gyro_radps: 0.25}\n",
      6.0, 4, &counts);
  EXPECT_EQ(counts.imu_dropped, 100);                               // 0.5 s at 200 Hz
  EXPECT_NEAR(static_cast<double>(counts.imu_spiked), 20.0, 14.0);  // 200 x 0.1, sigma 4.2
  EXPECT_EQ(counts.imu_clipped, 200);
  long spiked = 0;
  for (const SensorEvent& e : events) {
    if (e.kind != SensorEvent::Kind::kImu) continue;
    const double s = seconds_of(e.imu.t);
    EXPECT_FALSE(s >= 1.0 && s < 1.5);
    const Eigen::Vector3d clean_accel(0.5, -0.2, 9.81), clean_gyro(0.01, 0.02, -0.3);
    if (s >= 4.0 && s < 5.0) {
      EXPECT_EQ(e.imu.accel, Eigen::Vector3d(0.5, -0.2, 8.0));
      EXPECT_EQ(e.imu.gyro, Eigen::Vector3d(0.01, 0.02, -0.25));
    } else if ((e.imu.accel - clean_accel).norm() > 1e-12) {
      EXPECT_TRUE(s >= 2.0 && s < 3.0);
      EXPECT_NEAR((e.imu.accel - clean_accel).norm(), 40.0, 1e-9);
      EXPECT_NEAR((e.imu.gyro - clean_gyro).norm(), 4.0, 1e-9);
      ++spiked;
    }
  }
  EXPECT_EQ(spiked, counts.imu_spiked);
}

TEST(FaultInjectingStream, BlackoutExposureAndBlurChangeThePixelsOfTheirWindow) {
  const auto events = inject(
      "- {type: blackout, start_s: 1, duration_s: 1}\n"
      "- {type: exposure, start_s: 2, duration_s: 1, gain: 3}\n");
  int k = 0;
  for (const SensorEvent& e : events) {
    if (e.kind != SensorEvent::Kind::kStereo) continue;
    const double s = seconds_of(e.stereo.t);
    const double clean = k % 200 + 20;
    const double expected = s >= 1.0 && s < 2.0   ? 0.0
                            : s >= 2.0 && s < 3.0 ? std::min(255.0, 3.0 * clean)
                                                  : clean;
    EXPECT_EQ(cv::mean(e.stereo.left)[0], expected) << "frame " << k;
    EXPECT_EQ(cv::mean(e.stereo.right)[0], expected) << "frame " << k;
    ++k;
  }
  // A vertical edge blurred over 9 px: the step becomes a ramp 9 px wide.
  class EdgeStream final : public SensorStream {
   public:
    std::optional<SensorEvent> next() override {
      if (done_) return std::nullopt;
      done_ = true;
      SensorEvent e;
      e.kind = SensorEvent::Kind::kStereo;
      e.stereo.t = kEpoch;
      e.stereo.left = cv::Mat(16, 64, CV_8UC1, cv::Scalar(0));
      e.stereo.left(cv::Rect(32, 0, 32, 16)).setTo(180);
      e.stereo.right = e.stereo.left.clone();
      return e;
    }
    std::size_t stereo_frames() const override { return 1; }
    std::string name() const override { return "edge"; }

   private:
    bool done_ = false;
  };
  FaultInjectingStream blurred(std::make_unique<EdgeStream>(),
                               plan_of("- {type: motion_blur, start_s: 0, duration_s: 1, "
                                       "length_px: 9}"),
                               FaultScene{});
  const auto edge = drain(blurred);
  ASSERT_EQ(edge.size(), 1u);
  const cv::Mat row = edge[0].stereo.left.row(8);
  int ramp = 0;
  for (int u = 0; u < row.cols; ++u)
    ramp += row.at<unsigned char>(u) > 0 && row.at<unsigned char>(u) < 180;
  EXPECT_EQ(ramp, 8);  // 9 px box: 8 pixels between the two levels
}

TagMap two_bundles() {
  TagMap map;
  map.bundles.push_back(
      make_tag_bundle("pier1", Pose(Eigen::Vector3d(10, 0, 4), facing_minus_x()), 0, 0.16, 0.04));
  map.bundles.push_back(
      make_tag_bundle("pier2", Pose(Eigen::Vector3d(35, 0, 4), facing_minus_x()), 4, 0.16, 0.04));
  return map;
}

TEST(MapFaults, ChangeTheMapAsTheWorldsFaultLooksToThePipeline) {
  const TagMap map = two_bundles();
  const TagMap faulty = apply_map_faults(
      map, plan_of("- {type: unmapped_tag, tag: 1}\n"
                   "- {type: wrong_tag_id, tag: 2, as: 5}\n"
                   "- {type: moved_bundle, bundle: pier2, offset_m: [0.3, 0, 0]}\n"));
  std::size_t b = 0, t = 0;
  EXPECT_FALSE(faulty.find(1, &b, &t));
  // Tag 2 (pier 1) reads as 5: the map places it where 5 is, in pier 2.
  ASSERT_TRUE(faulty.find(2, &b, &t));
  EXPECT_EQ(faulty.bundles[b].name, "pier2");
  std::size_t b5 = 0, t5 = 0;
  ASSERT_TRUE(faulty.find(5, &b5, &t5));
  EXPECT_EQ((faulty.bundles[b].tags[t].T_bundle_tag.p - faulty.bundles[b5].tags[t5].T_bundle_tag.p)
                .norm(),
            0.0);
  EXPECT_EQ(faulty.bundles[0].tags.size(), 2u);  // 0 and 3 left in pier 1
  // The world's bundle moved by +0.3 m in x: the map's by -0.3 m.
  EXPECT_NEAR((faulty.bundles[1].T_world_bundle.p - map.bundles[1].T_world_bundle.p -
               Eigen::Vector3d(-0.3, 0, 0))
                  .norm(),
              0.0, 1e-12);
  EXPECT_EQ(faulty.bundles[0].T_world_bundle.p, map.bundles[0].T_world_bundle.p);

  const std::string unknown =
      test::error_of([&] { apply_map_faults(map, plan_of("- {type: unmapped_tag, tag: 77}")); });
  EXPECT_NE(unknown.find("faults.yaml"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("tag 77 is not in the tag map"), std::string::npos) << unknown;
  const std::string bundle = test::error_of([&] {
    apply_map_faults(map, plan_of("- {type: moved_bundle, bundle: pier9, offset_m: [0, 0, 1]}"));
  });
  EXPECT_NE(bundle.find("bundle 'pier9'"), std::string::npos) << bundle;
}

TEST(MapFaults, InstallationErrorMovesEveryBundleBySeededAmounts) {
  const TagMap map = two_bundles();
  const std::string yaml = "- {type: installation_error, sigma_m: 0.05, sigma_rad: 0.01}";
  const TagMap a = apply_map_faults(map, plan_of(yaml, 9));
  const TagMap b = apply_map_faults(map, plan_of(yaml, 9));
  const TagMap c = apply_map_faults(map, plan_of(yaml, 10));
  for (std::size_t i = 0; i < map.bundles.size(); ++i) {
    const double moved = (a.bundles[i].T_world_bundle.p - map.bundles[i].T_world_bundle.p).norm();
    EXPECT_GT(moved, 0.0);
    EXPECT_LT(moved, 0.05 * 6.0);  // a 3-D normal of 5 cm per axis, far below 6 sigma
    EXPECT_GT(a.bundles[i].T_world_bundle.q.angularDistance(map.bundles[i].T_world_bundle.q), 0.0);
    EXPECT_EQ(a.bundles[i].T_world_bundle.p, b.bundles[i].T_world_bundle.p);
    EXPECT_NE(a.bundles[i].T_world_bundle.p, c.bundles[i].T_world_bundle.p);
  }
}

TEST(FaultInjectingStream, OcclusionCoversHalfTheBundleWhereTheCameraSeesIt) {
  // A camera 3 m in front of pier 1's bundle, looking at it (the bundle's z
  // out of the tags points at the camera): IMU = camera, world from IMU.
  CameraCalibration camera;
  camera.intrinsics = Eigen::Vector4d(300, 300, 32, 24);
  camera.width = 64;
  camera.height = 48;
  CameraChain cameras;
  cameras.cameras = {camera, camera};
  const TagMap tags = two_bundles();
  const Pose& T_world_bundle = tags.bundles[0].T_world_bundle;
  // Camera frame: x right, y down, z forward = the bundle's -z.
  const Pose T_bundle_cam(Eigen::Vector3d(0, 0, 3),
                          Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())));
  FaultScene scene;
  scene.cameras = cameras;
  scene.world_tags = tags;
  scene.T_world_imu = {{kEpoch - 1'000'000'000, T_world_bundle * T_bundle_cam},
                       {kEpoch + 10'000'000'000, T_world_bundle * T_bundle_cam}};
  FaultInjectingStream stream(
      std::make_unique<SyntheticStream>(0.5),
      plan_of("- {type: bundle_occlusion, start_s: 0, duration_s: 1, bundle: pier1}"), scene);
  const auto events = drain(stream);
  EXPECT_EQ(stream.counts().frames_occluded, 2 * 15);
  for (const SensorEvent& e : events) {
    if (e.kind != SensorEvent::Kind::kStereo) continue;
    // The bundle is 0.36 m + borders wide, ~40 px at 3 m: its left half (the
    // bundle's -x, the image's left) covered by grey 90.
    const cv::Mat covered = e.stereo.left == 90;
    EXPECT_GT(cv::countNonZero(covered), 300);
    EXPECT_EQ(cv::countNonZero(covered(cv::Rect(34, 0, 30, 48))), 0);  // the other half
  }
  const std::string blind = test::error_of([&] {
    FaultInjectingStream(std::make_unique<SyntheticStream>(0.5),
                         plan_of("- {type: bundle_occlusion, start_s: 0, duration_s: 1, "
                                 "bundle: pier1}"),
                         FaultScene{});
  });
  EXPECT_NE(blind.find("needs the flight's ground truth"), std::string::npos) << blind;
}

}  // namespace
}  // namespace fmc
