// The IMU spike filter (frontends/imu_spike_filter.hpp): real EuRoC IMU
// streams pass untouched, single-sample spikes are held out, a step that
// lasts is kept after one sample.
#include "frontends/imu_spike_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "core/config.hpp"
#include "frontends/euroc_dataset.hpp"
#include "tests/support/error_message.hpp"

namespace fmc {
namespace {

const std::string kShared = FMC_SHARED_DIR;

// A hovering IMU at 200 Hz: gravity and white noise at the simulator's D455
// level (0.3 m/s^2, 0.03 rad/s per sample).
std::vector<ImuSample> noisy_hover(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> accel(0.0, 0.3), gyro(0.0, 0.03);
  std::vector<ImuSample> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i].t = static_cast<TimeNs>(i) * 5'000'000;
    out[i].accel = Eigen::Vector3d(accel(rng), accel(rng), 9.81 + accel(rng));
    out[i].gyro = Eigen::Vector3d(gyro(rng), gyro(rng), gyro(rng));
  }
  return out;
}

TEST(ImuSpikeFilter, RealEurocStreamsPassUntouched) {
  // The rotors' vibration on EuRoC's ADIS16448: sample-to-sample jumps of
  // 2 m/s^2 (median) to 11.9 m/s^2, up to 16x the last second's median.
  int files = 0;
  for (const std::string& path : {kShared + "/data/real/euroc/V102_imu0.csv",
                                  kShared + "/data/real/euroc_v101_micro/mav0/imu0/data.csv"}) {
    if (!std::filesystem::exists(path)) continue;
    ++files;
    ImuSpikeFilter filter;
    ImuSaturationCounter saturation;
    for (const ImuSample& s : read_euroc_imu(path)) {
      saturation.add(s);
      const ImuSample out = filter.filter(s);
      ASSERT_EQ(out.accel, s.accel) << path << " at " << s.t;
      ASSERT_EQ(out.gyro, s.gyro) << path << " at " << s.t;
    }
    EXPECT_EQ(filter.spikes(), 0) << path;
    EXPECT_EQ(saturation.clipped(), 0) << path;
  }
  if (files == 0) GTEST_SKIP() << "real EuRoC IMU files absent (" << kShared << "/data/real)";
}

TEST(ImuSpikeFilter, HoldsOutSingleSampleSpikes) {
  std::vector<ImuSample> clean = noisy_hover(4000, 1);
  std::vector<ImuSample> spiked = clean;
  std::mt19937 rng(2);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::size_t> at;
  for (std::size_t i = 300; i < spiked.size(); i += 97) {
    Eigen::Vector3d a(normal(rng), normal(rng), normal(rng)),
        g(normal(rng), normal(rng), normal(rng));
    spiked[i].accel += 30.0 * a.normalized();  // the fault study's spikes
    spiked[i].gyro += 2.0 * g.normalized();
    at.push_back(i);
  }
  ImuSpikeFilter filter;
  std::size_t k = 0;
  for (std::size_t i = 0; i < spiked.size(); ++i) {
    const ImuSample out = filter.filter(spiked[i]);
    if (k < at.size() && at[k] == i) {
      // Replaced by the last reading: off by one sample's noise, not 30 m/s^2.
      EXPECT_EQ(out.accel, clean[i - 1].accel) << i;
      EXPECT_EQ(out.gyro, clean[i - 1].gyro) << i;
      ++k;
    } else {
      EXPECT_EQ(out.accel, clean[i].accel) << i;
      EXPECT_EQ(out.gyro, clean[i].gyro) << i;
    }
  }
  EXPECT_EQ(filter.spikes(), 2 * static_cast<long>(at.size()));  // accelerometer and gyro each
}

TEST(ImuSpikeFilter, KeepsAStepThatLastsAfterOneSample) {
  std::vector<ImuSample> samples = noisy_hover(1000, 3);
  for (std::size_t i = 600; i < samples.size(); ++i) samples[i].accel.x() += 20.0;  // a knock
  ImuSpikeFilter filter;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const ImuSample out = filter.filter(samples[i]);
    if (i == 600)
      EXPECT_EQ(out.accel, samples[599].accel);
    else
      EXPECT_EQ(out.accel, samples[i].accel) << i;
  }
  EXPECT_EQ(filter.spikes(), 1);
  // Off: everything passes.
  ImuSpikeFilter off(ImuSpikeSettings{0.0, 5.0, 0.5});
  for (const ImuSample& s : samples) EXPECT_EQ(off.filter(s).accel, s.accel);
  EXPECT_EQ(off.spikes(), 0);
}

TEST(ImuSaturationCounter, CountsReadingsHeldAtTheRangeOnly) {
  // A manoeuvre whose forward acceleration rises to 20 m/s^2 on a sensor
  // clipping at 16: the samples held at 16 from the third one on.
  std::vector<ImuSample> samples = noisy_hover(1000, 4);
  int held = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double s = static_cast<double>(i) / 200.0;
    samples[i].accel.x() += 20.0 * std::exp(-0.5 * std::pow((s - 2.5) / 0.5, 2));
    if (samples[i].accel.x() > 16.0) {
      samples[i].accel.x() = 16.0;
      ++held;
    }
  }
  ASSERT_GT(held, 50);
  ImuSaturationCounter counter;
  for (const ImuSample& s : samples) counter.add(s);
  // The first two of a run are not counted; where the ramp crosses 16 the
  // noise (0.3 m/s^2) splits the run a few times, two samples each.
  EXPECT_LE(counter.clipped(), held - 2);
  EXPECT_GE(counter.clipped(), held - 12);
  // A noise-free constant (a simulator without noise) is no clipping.
  ImuSaturationCounter still;
  ImuSample constant;
  constant.accel = Eigen::Vector3d(0.0, 0.0, 9.81);
  for (int i = 0; i < 100; ++i) {
    constant.t = i * 5'000'000;
    still.add(constant);
  }
  EXPECT_EQ(still.clipped(), 0);
}

TEST(ImuSpikeFilter, SettingsAreChecked) {
  const auto settings = [](const std::string& yaml) {
    return read_imu_spike_settings(ConfigNode::parse(yaml, "pipeline.yaml"));
  };
  EXPECT_EQ(settings("{ratio: 0}").ratio, 0.0);
  const std::string low = test::error_of([&] { settings("{ratio: 1}"); });
  EXPECT_NE(low.find("ratio"), std::string::npos) << low;
  EXPECT_NE(test::error_of([&] { settings("{gyro_floor_radps: -1}"); }).find("gyro_floor_radps"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] { settings("{ratoi: 25}"); }).find("ratoi"), std::string::npos);
}

}  // namespace
}  // namespace fmc
