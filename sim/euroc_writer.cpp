#include "sim/euroc_writer.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/error.hpp"
#include "core/output_file.hpp"

namespace fmc {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

File open_for_writing(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  File f(std::fopen(path.c_str(), "w"));
  if (!f) throw InputError(path + ": cannot open for writing");
  return f;
}

}  // namespace

void write_euroc_imu(const std::string& csv_path, const std::vector<ImuSample>& samples) {
  File f = open_for_writing(csv_path);
  std::fprintf(f.get(),
               "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
               "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
  for (const auto& s : samples) {
    std::fprintf(f.get(), "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", static_cast<long long>(s.t),
                 s.gyro.x(), s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
  }
  check_output(f.get(), csv_path);
}

void write_euroc_groundtruth(const std::string& csv_path,
                             const std::vector<GroundTruthState>& states) {
  File f = open_for_writing(csv_path);
  std::fprintf(
      f.get(),
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], "
      "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
      "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
      "b_a_RS_S_z [m s^-2]\n");
  for (const auto& s : states) {
    const Eigen::Quaterniond& q = s.T_world_body.q;
    std::fprintf(f.get(), "%lld", static_cast<long long>(s.t));
    const double values[16] = {s.T_world_body.p.x(),
                               s.T_world_body.p.y(),
                               s.T_world_body.p.z(),
                               q.w(),
                               q.x(),
                               q.y(),
                               q.z(),
                               s.v_world.x(),
                               s.v_world.y(),
                               s.v_world.z(),
                               s.gyro_bias.x(),
                               s.gyro_bias.y(),
                               s.gyro_bias.z(),
                               s.accel_bias.x(),
                               s.accel_bias.y(),
                               s.accel_bias.z()};
    for (const double v : values) std::fprintf(f.get(), ",%.17g", v);
    std::fprintf(f.get(), "\n");
  }
  check_output(f.get(), csv_path);
}

void write_euroc_image_list(const std::string& csv_path, const std::vector<ImageEntry>& entries) {
  File f = open_for_writing(csv_path);
  std::fprintf(f.get(), "#timestamp [ns],filename\n");
  for (const auto& e : entries)
    std::fprintf(f.get(), "%lld,%s\n", static_cast<long long>(e.t), e.filename.c_str());
  check_output(f.get(), csv_path);
}

}  // namespace fmc
