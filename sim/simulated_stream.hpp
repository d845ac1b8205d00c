// The simulator as a SensorStream: a run consumes a simulated flight without
// writing images to disk. The next stereo frame renders in the background
// while the consumer works on the current one.
#pragma once

#include <future>
#include <memory>

#include "frontends/sensor_stream.hpp"
#include "sim/flight_simulation.hpp"

namespace fmc {

class SimulatedFlightStream final : public SensorStream {
 public:
  // From `start_s` after the flight's first IMU sample on (0: all of it);
  // frames before are not rendered.
  SimulatedFlightStream(std::shared_ptr<const SimulatedFlight> flight, std::string name,
                        double start_s = 0.0);
  ~SimulatedFlightStream() override;

  std::optional<SensorEvent> next() override;
  std::size_t stereo_frames() const override { return flight_->frames() - first_frame_; }
  std::string name() const override { return name_; }
  const SimulatedFlight& flight() const { return *flight_; }

 private:
  void prefetch(std::size_t frame);

  std::shared_ptr<const SimulatedFlight> flight_;
  std::string name_;
  std::size_t next_imu_ = 0, next_frame_ = 0, first_frame_ = 0;
  std::future<std::pair<cv::Mat, cv::Mat>> pending_;  // frame next_frame_, rendering
};

}  // namespace fmc
