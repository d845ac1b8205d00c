// Writing simulated flights as EuRoC/ASL folders (mav0/imu0,
// mav0/state_groundtruth_estimate0, mav0/camN), 17 significant digits so the
// project's readers get back the very values written.
#pragma once

#include <string>
#include <vector>

#include "core/euroc_layout.hpp"
#include "core/imu_sample.hpp"

namespace fmc {

void write_euroc_imu(const std::string& csv_path, const std::vector<ImuSample>& samples);
void write_euroc_groundtruth(const std::string& csv_path,
                             const std::vector<GroundTruthState>& states);
void write_euroc_image_list(const std::string& csv_path, const std::vector<ImageEntry>& entries);

}  // namespace fmc
