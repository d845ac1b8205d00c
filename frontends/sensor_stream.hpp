// What a run consumes: IMU samples and stereo frames in timestamp order, from
// a recorded flight (EuRoC/ASL folder, ROS1 bag) or straight from the
// simulator. Images are loaded (or rendered) only when their event is reached.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/imu_sample.hpp"

namespace fmc {

struct StereoFrame {
  TimeNs t = 0;
  cv::Mat left, right;  // mono8, raw (distorted)
};

// A reading of another sensor for the factors that name its source (a
// barometer's altitude for `{type: altitude, source: baro}`), in the IMU's
// clock.
struct SourceMeasurement {
  std::string source;
  TimeNs t = 0;
  std::vector<double> values;
};

struct SensorEvent {
  enum class Kind { kImu, kStereo, kMeasurement };
  Kind kind = Kind::kImu;
  ImuSample imu;                  // when kind == kImu
  StereoFrame stereo;             // when kind == kStereo
  SourceMeasurement measurement;  // when kind == kMeasurement
  TimeNs t() const {
    return kind == Kind::kImu ? imu.t : kind == Kind::kStereo ? stereo.t : measurement.t;
  }
};

class SensorStream {
 public:
  virtual ~SensorStream() = default;
  // The next event; IMU before a frame of the same stamp. nullopt at the end.
  virtual std::optional<SensorEvent> next() = 0;
  // Total stereo frames, for progress reports.
  virtual std::size_t stereo_frames() const = 0;
  // A short name for messages ("euroc:/data/V1_01", "sim:zigzag_sunny.yaml").
  virtual std::string name() const = 0;
};

// `stream` without its first `seconds` (from its first event): a recording
// cut mid-flight. The events before are read and dropped here, at once.
std::unique_ptr<SensorStream> skip_start(std::unique_ptr<SensorStream> stream, double seconds);
// `stream` up to `seconds` after its first event (0: all of it): the first
// part of a recording.
std::unique_ptr<SensorStream> keep_first(std::unique_ptr<SensorStream> stream, double seconds);
// `stream` from its first event at or after `t_first` on (a resumed run).
std::unique_ptr<SensorStream> skip_until(std::unique_ptr<SensorStream> stream, TimeNs t_first);

// An EuRoC/ASL folder (mav0/imu0, mav0/cam0, mav0/cam1). Stereo frames are
// pairs of cam0/cam1 entries with equal stamps; an image that is missing,
// unreadable or not width x height (when given) is an error naming the file.
// Each of `sources` is read from mav0/SOURCE/data.csv (t[ns], values) as
// measurement events; a source without its file is an error.
std::unique_ptr<SensorStream> open_euroc_stream(const std::string& directory, int width = 0,
                                                int height = 0,
                                                const std::vector<std::string>& sources = {});

}  // namespace fmc
