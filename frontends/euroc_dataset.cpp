#include "frontends/euroc_dataset.hpp"

#include "core/delimited_file.hpp"

namespace fmc {
namespace {

void check_increasing(const DelimitedFile& file, bool has_previous, TimeNs previous, TimeNs t) {
  if (has_previous && t <= previous) {
    file.fail("timestamp " + std::to_string(t) + " ns is not after the previous one (" +
              std::to_string(previous) + " ns); stamps must increase");
  }
}

}  // namespace

std::vector<ImuSample> read_euroc_imu(const std::string& csv_path) {
  DelimitedFile file(csv_path, ',');
  std::vector<ImuSample> samples;
  static const char* const kNames[] = {"w_x", "w_y", "w_z", "a_x", "a_y", "a_z"};
  while (file.next()) {
    file.expect_at_least(7, "t[ns], w_x, w_y, w_z, a_x, a_y, a_z");
    ImuSample s;
    s.t = file.nanoseconds(0);
    check_increasing(file, !samples.empty(), samples.empty() ? 0 : samples.back().t, s.t);
    for (int i = 0; i < 3; ++i) s.gyro[i] = file.number(1 + i, kNames[i]);
    for (int i = 0; i < 3; ++i) s.accel[i] = file.number(4 + i, kNames[3 + i]);
    samples.push_back(s);
  }
  return samples;
}

std::vector<SourceMeasurement> read_euroc_measurements(const std::string& csv_path,
                                                       const std::string& source) {
  DelimitedFile file(csv_path, ',');
  std::vector<SourceMeasurement> out;
  while (file.next()) {
    file.expect_at_least(2, "t[ns], one value or more");
    if (!out.empty() && file.size() != out.front().values.size() + 1)
      file.fail("has " + std::to_string(file.size() - 1) + " values, the first line " +
                std::to_string(out.front().values.size()));
    SourceMeasurement m;
    m.source = source;
    m.t = file.nanoseconds(0);
    check_increasing(file, !out.empty(), out.empty() ? 0 : out.back().t, m.t);
    for (std::size_t i = 1; i < file.size(); ++i) {
      const std::string what = "value " + std::to_string(i);
      m.values.push_back(file.number(i, what.c_str()));
    }
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<GroundTruthState> read_euroc_groundtruth(const std::string& csv_path) {
  DelimitedFile file(csv_path, ',');
  std::vector<GroundTruthState> states;
  static const char* const kNames[] = {"p_x",  "p_y",  "p_z",  "q_w", "q_x",  "q_y",
                                       "q_z",  "v_x",  "v_y",  "v_z", "bw_x", "bw_y",
                                       "bw_z", "ba_x", "ba_y", "ba_z"};
  while (file.next()) {
    file.expect_at_least(17, "t[ns], p (3), q w,x,y,z (4), v (3), gyro bias (3), accel bias (3)");
    GroundTruthState s;
    s.t = file.nanoseconds(0);
    check_increasing(file, !states.empty(), states.empty() ? 0 : states.back().t, s.t);
    double v[16];
    for (int i = 0; i < 16; ++i) v[i] = file.number(1 + i, kNames[i]);
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-2)
      file.fail("quaternion norm " + std::to_string(q.norm()) + " is not 1");
    s.T_world_body = Pose(Eigen::Vector3d(v[0], v[1], v[2]), q.normalized());
    s.v_world = Eigen::Vector3d(v[7], v[8], v[9]);
    s.gyro_bias = Eigen::Vector3d(v[10], v[11], v[12]);
    s.accel_bias = Eigen::Vector3d(v[13], v[14], v[15]);
    states.push_back(s);
  }
  return states;
}

std::vector<ImageEntry> read_euroc_image_list(const std::string& csv_path) {
  DelimitedFile file(csv_path, ',');
  std::vector<ImageEntry> entries;
  while (file.next()) {
    file.expect_at_least(2, "t[ns], filename");
    ImageEntry e{file.nanoseconds(0), file.fields()[1]};
    check_increasing(file, !entries.empty(), entries.empty() ? 0 : entries.back().t, e.t);
    if (e.filename.empty() || e.filename.find("..") != std::string::npos)
      file.fail("bad image file name '" + e.filename + "'");
    entries.push_back(e);
  }
  return entries;
}

}  // namespace fmc
