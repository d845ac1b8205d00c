// Reading EuRoC/ASL dataset folders (mav0/imu0, mav0/camN,
// mav0/state_groundtruth_estimate0). Bad lines, non-increasing stamps and
// non-finite values are errors naming the file and the line.
#pragma once

#include <string>
#include <vector>

#include "core/euroc_layout.hpp"
#include "core/imu_sample.hpp"
#include "frontends/sensor_stream.hpp"

namespace fmc {

// imu0/data.csv: t[ns], w_x, w_y, w_z, a_x, a_y, a_z.
std::vector<ImuSample> read_euroc_imu(const std::string& csv_path);
// state_groundtruth_estimate0/data.csv: t, p (3), q (w,x,y,z), v (3), b_w (3), b_a (3).
std::vector<GroundTruthState> read_euroc_groundtruth(const std::string& csv_path);
// SOURCE/data.csv of another sensor: t[ns], then its values (as many on
// every line as on the first).
std::vector<SourceMeasurement> read_euroc_measurements(const std::string& csv_path,
                                                       const std::string& source);
// camN/data.csv: t[ns], filename.
std::vector<ImageEntry> read_euroc_image_list(const std::string& csv_path);

}  // namespace fmc
