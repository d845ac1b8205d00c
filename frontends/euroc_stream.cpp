// EuRoC/ASL folder as a SensorStream: the IMU and image lists are read up
// front (small), the images one stereo frame at a time.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "core/error.hpp"
#include "frontends/euroc_dataset.hpp"
#include "frontends/image_decoder.hpp"
#include "frontends/sensor_stream.hpp"

namespace fmc {
namespace {

class EurocStream final : public SensorStream {
 public:
  EurocStream(const std::string& directory, int width, int height,
              const std::vector<std::string>& sources)
      : layout_(directory), width_(width), height_(height) {
    for (const std::string& source : sources) {
      const std::string csv = layout_.root() + "/mav0/" + source + "/data.csv";
      if (!std::filesystem::is_regular_file(csv))
        throw InputError(csv + ": missing (the pipeline has factors on source '" + source +
                         "': its readings go in mav0/" + source + "/data.csv as t[ns], values)");
      std::vector<SourceMeasurement> m = read_euroc_measurements(csv, source);
      measurements_.insert(measurements_.end(), std::make_move_iterator(m.begin()),
                           std::make_move_iterator(m.end()));
    }
    // Several sources merged by stamp (each already increasing).
    std::stable_sort(
        measurements_.begin(), measurements_.end(),
        [](const SourceMeasurement& a, const SourceMeasurement& b) { return a.t < b.t; });
    imu_ = read_euroc_imu(layout_.imu_csv());
    if (imu_.empty())
      throw InputError(layout_.imu_csv() + ": no IMU samples (empty or header only)");
    const std::vector<ImageEntry> left = read_euroc_image_list(layout_.camera_csv(0));
    const std::vector<ImageEntry> right = read_euroc_image_list(layout_.camera_csv(1));
    for (const int camera : {0, 1})
      if ((camera == 0 ? left : right).empty())
        throw InputError(layout_.camera_csv(camera) + ": no images (empty or header only)");
    // Pair cam0 and cam1 by equal stamps (both lists increase).
    std::size_t j = 0;
    for (const auto& l : left) {
      while (j < right.size() && right[j].t < l.t) ++j;
      if (j < right.size() && right[j].t == l.t) pairs_.push_back({l, right[j]});
    }
    if (pairs_.empty()) {
      throw InputError(layout_.camera_csv(1) + ": no image stamp matches one of " +
                       layout_.camera_csv(0) + "; stereo frames need equal stamps");
    }
    // A frame of one camera without the other's is left out, and said so.
    const std::size_t unpaired = left.size() + right.size() - 2 * pairs_.size();
    if (unpaired > 0)
      std::fprintf(stderr,
                   "%s: warning: %zu of %zu cam0 and %zu of %zu cam1 images have no image of the "
                   "other camera at their stamp; skipped\n",
                   layout_.root().c_str(), left.size() - pairs_.size(), left.size(),
                   right.size() - pairs_.size(), right.size());
  }

  // The earliest of the next IMU sample, measurement and frame; at equal
  // stamps in that order (a frame's IMU and readings before it).
  std::optional<SensorEvent> next() override {
    constexpr TimeNs kNone = std::numeric_limits<TimeNs>::max();
    const TimeNs t_imu = next_imu_ < imu_.size() ? imu_[next_imu_].t : kNone;
    const TimeNs t_measurement =
        next_measurement_ < measurements_.size() ? measurements_[next_measurement_].t : kNone;
    const TimeNs t_frame = next_frame_ < pairs_.size() ? pairs_[next_frame_].first.t : kNone;
    if (t_imu == kNone && t_measurement == kNone && t_frame == kNone) return std::nullopt;
    SensorEvent e;
    if (t_imu != kNone && t_imu <= t_measurement && t_imu <= t_frame) {
      e.kind = SensorEvent::Kind::kImu;
      e.imu = imu_[next_imu_++];
      return e;
    }
    if (t_measurement != kNone && t_measurement <= t_frame) {
      e.kind = SensorEvent::Kind::kMeasurement;
      e.measurement = measurements_[next_measurement_++];
      return e;
    }
    const auto& [l, r] = pairs_[next_frame_++];
    e.kind = SensorEvent::Kind::kStereo;
    e.stereo.t = l.t;
    e.stereo.left = load(0, l);
    e.stereo.right = load(1, r);
    return e;
  }

  std::size_t stereo_frames() const override { return pairs_.size(); }
  std::string name() const override { return "euroc:" + layout_.root(); }

 private:
  cv::Mat load(int camera, const ImageEntry& entry) const {
    const std::string file = layout_.camera_dir(camera) + "/data/" + entry.filename;
    // Checked first: OpenCV would print its own warning for a missing file.
    if (!std::filesystem::is_regular_file(file)) throw InputError(file + ": missing image");
    cv::Mat image = read_gray_image(file);
    if ((width_ > 0 && image.cols != width_) || (height_ > 0 && image.rows != height_)) {
      throw InputError(file + ": image is " + std::to_string(image.cols) + "x" +
                       std::to_string(image.rows) + ", the calibration says " +
                       std::to_string(width_) + "x" + std::to_string(height_));
    }
    return image;
  }

  EurocLayout layout_;
  int width_, height_;
  std::vector<ImuSample> imu_;
  std::vector<std::pair<ImageEntry, ImageEntry>> pairs_;
  std::vector<SourceMeasurement> measurements_;
  std::size_t next_imu_ = 0, next_frame_ = 0, next_measurement_ = 0;
};

}  // namespace

std::unique_ptr<SensorStream> open_euroc_stream(const std::string& directory, int width, int height,
                                                const std::vector<std::string>& sources) {
  return std::make_unique<EurocStream>(directory, width, height, sources);
}

}  // namespace fmc
