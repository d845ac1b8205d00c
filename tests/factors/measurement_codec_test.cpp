#include <gtest/gtest.h>

#include <random>

#include "factors/bundle_tag_factor.hpp"
#include "factors/imu_preintegration.hpp"
#include "factors/stereo_reprojection_factor.hpp"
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

}  // namespace
}  // namespace fmc
