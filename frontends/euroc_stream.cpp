// EuRoC/ASL folder as a SensorStream: the IMU and image lists are read up
// front (small), the images one stereo frame at a time.
#include <cstdio>
#include <filesystem>

#include "core/error.hpp"
#include "frontends/euroc_dataset.hpp"
#include "frontends/image_decoder.hpp"
#include "frontends/sensor_stream.hpp"

namespace fmc {
namespace {

class EurocStream final : public SensorStream {
 public:
  EurocStream(const std::string& directory, int width, int height)
      : layout_(directory), width_(width), height_(height) {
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

  std::optional<SensorEvent> next() override {
    const bool imu_left = next_imu_ < imu_.size();
    const bool frames_left = next_frame_ < pairs_.size();
    if (!imu_left && !frames_left) return std::nullopt;
    SensorEvent e;
    if (imu_left && (!frames_left || imu_[next_imu_].t <= pairs_[next_frame_].first.t)) {
      e.kind = SensorEvent::Kind::kImu;
      e.imu = imu_[next_imu_++];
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
  std::size_t next_imu_ = 0, next_frame_ = 0;
};

}  // namespace

std::unique_ptr<SensorStream> open_euroc_stream(const std::string& directory, int width,
                                                int height) {
  return std::make_unique<EurocStream>(directory, width, height);
}

}  // namespace fmc
