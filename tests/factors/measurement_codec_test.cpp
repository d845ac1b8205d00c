#include <gtest/gtest.h>

#include <random>

#include "factors/bundle_tag_factor.hpp"
#include "factors/imu_preintegration.hpp"
#include "factors/marginalization_prior.hpp"
#include "factors/stereo_reprojection_factor.hpp"
#include "factors/tag_photometric_factor.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

using test::error_of;

// The typed measurements' codecs: decoding a record's values and encoding
// them again gives the same values to the bit (random values; quaternions of
// the poses unit ones, as Pose keeps them, with entries +-1/2 so that their
// norm is 1 exactly; the bundle tag's distortion code one of the three), and
// a bad distortion code is an error naming it.
TEST(FactorMeasurements, CodecsRoundTripToTheBit) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  const auto random_values = [&](int size) {
    std::vector<double> v(static_cast<std::size_t>(size));
    for (double& x : v) x = n(rng);
    return v;
  };
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<double> imu = random_values(ImuPreintegrationMeasurement::kSize);
    EXPECT_EQ(ImuPreintegrationMeasurement::decode(imu).encode(), imu);
    const auto unit_quaternion_at = [&](std::vector<double>* v, std::size_t at) {
      for (std::size_t i = 0; i < 4; ++i) (*v)[at + i] = n(rng) > 0.0 ? 0.5 : -0.5;
    };
    std::vector<double> stereo = random_values(StereoReprojectionMeasurement::kSize);
    unit_quaternion_at(&stereo, 7);
    unit_quaternion_at(&stereo, 14);
    EXPECT_EQ(StereoReprojectionMeasurement::decode(stereo).encode(), stereo);
    std::vector<double> tag = random_values(BundleTagMeasurement::kSize);
    unit_quaternion_at(&tag, 8);
    tag[16] = static_cast<double>(trial % 3);
    EXPECT_EQ(BundleTagMeasurement::decode(tag).encode(), tag);
  }
  std::vector<double> tag(BundleTagMeasurement::kSize, 0.0);
  tag[16] = 1.5;
  EXPECT_EQ(error_of([&] { BundleTagMeasurement::decode(tag); }),
            "bundle_tag: distortion model 1.500000 is not 0 (none), 1 (radtan) or 2 "
            "(equidistant)");
}

// The variable-size measurements: a marginalisation prior's (its layout set
// by its states' kinds) and a tag's pixels (any quaternion kept as it is, not
// renormalised, so the refiner's records rebuild its costs bit for bit); what
// does not fit is an error naming the type.
TEST(FactorMeasurements, VariableSizeCodecsRoundTripToTheBit) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const std::vector<StateKind> kinds = {StateKind::kPose, StateKind::kSpeedBias};
  for (int rank = 1; rank <= 15; rank += 7) {
    std::vector<double> prior = {static_cast<double>(rank)};
    for (int i = 0; i < 16 + rank * 16; ++i) prior.push_back(n(rng));
    EXPECT_EQ(MarginalizationPriorMeasurement::decode(prior, kinds).encode(), prior);
  }
  EXPECT_NE(error_of([&] {
              MarginalizationPriorMeasurement::decode({16.0}, kinds);
            }).find("marginalization_prior: rank 16"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              MarginalizationPriorMeasurement::decode({1.0, 2.0}, kinds);
            }).find("marginalization_prior: expects 33 measurement values"),
            std::string::npos);

  std::vector<double> patch = {3.0, 1, 0, 1, 0, 0, 0, 1, 0, 1, 0.16};
  for (int i = 0; i < 14; ++i) patch.push_back(n(rng));  // two poses, raw quaternions
  patch.insert(patch.end(), {2.0, 4.0});
  for (int i = 0; i < 3 * 6; ++i) patch.push_back(n(rng));  // three pixels
  EXPECT_EQ(TagPhotometricPatchMeasurement::decode(patch).encode(), patch);
  std::vector<double> cut = patch;
  cut.pop_back();
  EXPECT_NE(error_of([&] {
              TagPhotometricPatchMeasurement::decode(cut);
            }).find("tag_photometric_patch measurement: 44 values do not make a 3x3 pattern"),
            std::string::npos);
  std::vector<double> grey = patch;
  grey[1] = 0.5;
  EXPECT_EQ(error_of([&] { TagPhotometricPatchMeasurement::decode(grey); }),
            "tag_photometric_patch measurement: pattern cells must be 0 (black) or 1 (white)");
}

}  // namespace
}  // namespace fmc
