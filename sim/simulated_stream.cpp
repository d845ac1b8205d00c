#include "sim/simulated_stream.hpp"

#include <cmath>

namespace fmc {

SimulatedFlightStream::SimulatedFlightStream(std::shared_ptr<const SimulatedFlight> flight,
                                             std::string name, double start_s)
    : flight_(std::move(flight)), name_(std::move(name)) {
  const auto& imu = flight_->imu();
  if (start_s > 0.0 && !imu.empty()) {
    const TimeNs start = imu.front().t + static_cast<TimeNs>(std::llround(start_s * 1e9));
    while (next_imu_ < imu.size() && imu[next_imu_].t < start) ++next_imu_;
    while (next_frame_ < flight_->frames() && flight_->frame_stamp(next_frame_) < start)
      ++next_frame_;
    first_frame_ = next_frame_;
  }
  prefetch(next_frame_);
}

SimulatedFlightStream::~SimulatedFlightStream() {
  if (pending_.valid()) pending_.wait();  // the render refers to the flight
}

void SimulatedFlightStream::prefetch(std::size_t frame) {
  if (frame >= flight_->frames()) return;
  pending_ = std::async(std::launch::async,
                        [flight = flight_, frame] { return flight->render_stereo(frame); });
}

std::optional<SensorEvent> SimulatedFlightStream::next() {
  const auto& imu = flight_->imu();
  const bool imu_left = next_imu_ < imu.size();
  const bool frames_left = next_frame_ < flight_->frames();
  if (!imu_left && !frames_left) return std::nullopt;
  SensorEvent e;
  if (imu_left && (!frames_left || imu[next_imu_].t <= flight_->frame_stamp(next_frame_))) {
    e.kind = SensorEvent::Kind::kImu;
    e.imu = imu[next_imu_++];
    return e;
  }
  e.kind = SensorEvent::Kind::kStereo;
  e.stereo.t = flight_->frame_stamp(next_frame_);
  std::tie(e.stereo.left, e.stereo.right) = pending_.get();
  prefetch(++next_frame_);
  return e;
}

}  // namespace fmc
