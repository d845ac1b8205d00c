#include "frontends/sensor_stream.hpp"

#include <cmath>

namespace fmc {
namespace {

class SkippedStartStream final : public SensorStream {
 public:
  // Drops events until `kept(t, t of the first event)` holds.
  template <typename Kept>
  SkippedStartStream(std::unique_ptr<SensorStream> inner, const Kept& kept)
      : inner_(std::move(inner)) {
    std::optional<TimeNs> t0;
    std::size_t skipped = 0;
    while ((first_ = inner_->next())) {
      if (!t0) t0 = first_->t();
      if (kept(first_->t(), *t0)) break;
      skipped += first_->kind == SensorEvent::Kind::kStereo;
    }
    const std::size_t total = inner_->stereo_frames();
    frames_ = total > skipped ? total - skipped : 0;
  }
  std::optional<SensorEvent> next() override {
    if (first_) return std::exchange(first_, std::nullopt);
    return inner_->next();
  }
  std::size_t stereo_frames() const override { return frames_; }
  std::string name() const override { return inner_->name(); }

 private:
  std::unique_ptr<SensorStream> inner_;
  std::optional<SensorEvent> first_;  // the first event kept
  std::size_t frames_ = 0;
};

// Ends once an event is more than `length` after the first one.
class CutEndStream final : public SensorStream {
 public:
  CutEndStream(std::unique_ptr<SensorStream> inner, TimeNs length)
      : inner_(std::move(inner)), length_(length) {}
  std::optional<SensorEvent> next() override {
    if (ended_) return std::nullopt;
    std::optional<SensorEvent> event = inner_->next();
    if (event && !t0_) t0_ = event->t();
    if (!event || event->t() - *t0_ > length_) {
      ended_ = true;
      return std::nullopt;
    }
    return event;
  }
  // The whole input's count: the frames in the cut are not known before it
  // is read (progress reports end early).
  std::size_t stereo_frames() const override { return inner_->stereo_frames(); }
  std::string name() const override { return inner_->name(); }

 private:
  std::unique_ptr<SensorStream> inner_;
  TimeNs length_;
  std::optional<TimeNs> t0_;
  bool ended_ = false;
};

}  // namespace

std::unique_ptr<SensorStream> keep_first(std::unique_ptr<SensorStream> stream, double seconds) {
  if (!(seconds > 0.0)) return stream;
  return std::make_unique<CutEndStream>(std::move(stream),
                                        static_cast<TimeNs>(std::llround(seconds * 1e9)));
}

std::unique_ptr<SensorStream> skip_start(std::unique_ptr<SensorStream> stream, double seconds) {
  if (!(seconds > 0.0)) return stream;
  const auto skip = static_cast<TimeNs>(std::llround(seconds * 1e9));
  return std::make_unique<SkippedStartStream>(
      std::move(stream), [skip](TimeNs t, TimeNs t0) { return t - t0 >= skip; });
}

std::unique_ptr<SensorStream> skip_until(std::unique_ptr<SensorStream> stream, TimeNs t_first) {
  return std::make_unique<SkippedStartStream>(std::move(stream),
                                              [t_first](TimeNs t, TimeNs) { return t >= t_first; });
}

}  // namespace fmc
