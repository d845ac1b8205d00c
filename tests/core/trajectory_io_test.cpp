#include "core/trajectory_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "core/output_file.hpp"
#include "core/so3.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/temp_path.hpp"

namespace fmc {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = test::temp_path(name);
  std::ofstream(path) << text;
  return path;
}

using test::error_of;

TEST(Time, ParsesDecimalSecondsExactly) {
  EXPECT_EQ(parse_seconds("1305031102.175304"), 1305031102175304000LL);
  EXPECT_EQ(parse_seconds("12"), 12'000'000'000LL);
  EXPECT_EQ(parse_seconds("-0.5"), -500'000'000LL);
  EXPECT_EQ(parse_seconds("0.0000000015"), 2LL);  // rounded at the ninth decimal
  EXPECT_EQ(parse_seconds("1e-3"), 1'000'000LL);
  EXPECT_FALSE(parse_seconds("abc").has_value());
  EXPECT_FALSE(parse_seconds("").has_value());
  EXPECT_FALSE(parse_seconds("nan").has_value());
  // Beyond int64 nanoseconds (9223372036.85 s): refused, not overflowed
  // (tests/fuzz/fuzz_delimited_files found 9305031105.0).
  EXPECT_EQ(parse_seconds("9223372035.999999999"), 9'223'372'035'999'999'999LL);
  EXPECT_FALSE(parse_seconds("9305031105.0").has_value());
  EXPECT_FALSE(parse_seconds("99999999999").has_value());
  EXPECT_FALSE(parse_seconds("1e300").has_value());
  EXPECT_EQ(format_seconds(12'000'000'001LL), "12.000000001");
  EXPECT_EQ(format_seconds(-1'500'000'000LL), "-1.500000000");
}

TEST(TrajectoryIo, TumRoundTrip) {
  Trajectory traj;
  for (int i = 0; i < 5; ++i) {
    traj.push_back({1'000'000'000LL * i + 7, Pose(Eigen::Vector3d(i, -i, 0.5 * i),
                                                  exp_so3(Eigen::Vector3d(0.1 * i, 0, 0.2)))});
  }
  const std::string path = test::temp_path("rt.tum");
  write_tum(path, traj);
  const Trajectory back = read_tum(path);
  ASSERT_EQ(back.size(), traj.size());
  for (std::size_t i = 0; i < traj.size(); ++i) {
    EXPECT_EQ(back[i].t, traj[i].t);
    EXPECT_LT((back[i].pose.p - traj[i].pose.p).norm(), 1e-9);
    EXPECT_LT(back[i].pose.q.angularDistance(traj[i].pose.q), 1e-8);
  }
}

TEST(TrajectoryIo, BadTumLinesNameFileAndLine) {
  const std::string few = write_temp("few.tum", "# comment\n0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0\n");
  EXPECT_EQ(error_of([&] { read_tum(few); }),
            few + ":3: expected 8 values 't x y z qx qy qz qw', got 6");
  const std::string word = write_temp("word.tum", "0.0 0 zero 0 0 0 0 1\n");
  EXPECT_EQ(error_of([&] { read_tum(word); }), word + ":1: expected a number for y, got 'zero'");
  const std::string nan = write_temp("nan.tum", "0.0 0 0 nan 0 0 0 1\n");
  EXPECT_EQ(error_of([&] { read_tum(nan); }), nan + ":1: non-finite value for z");
  const std::string back = write_temp("back.tum", "1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n");
  EXPECT_NE(error_of([&] {
              read_tum(back);
            }).find(back + ":2: timestamp 0.500000000 s is before the previous one"),
            std::string::npos);
  const std::string zero_q = write_temp("q.tum", "1.0 0 0 0 0 0 0 0\n");
  EXPECT_NE(error_of([&] { read_tum(zero_q); }).find(zero_q + ":1: quaternion norm"),
            std::string::npos);
  EXPECT_EQ(error_of([] { read_tum("/nonexistent/x.tum"); }),
            "/nonexistent/x.tum: cannot open file");
  // A line of a form feed alone is blank, as the whitespace split reads it
  // (tests/fuzz/fuzz_delimited_files found it read as a line of no fields).
  const std::string form_feed = write_temp("ff.tum", "\f\n\v\n0.0 0 0 0 0 0 0 1\n");
  EXPECT_EQ(read_trajectory(form_feed).size(), 1u);
  EXPECT_TRUE(read_trajectory(write_temp("ff_only.tum", "\f")).empty());
}

TEST(TrajectoryIo, ReadsEurocCsvWithWFirstQuaternions) {
  const std::string path =
      write_temp("gt.csv",
                 "#timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z, v_x\n"
                 "1403715523912143104, 1.0, 2.0, 3.0, 0.0, 1.0, 0.0, 0.0, 9\n");
  const Trajectory traj = read_trajectory(path);
  ASSERT_EQ(traj.size(), 1u);
  EXPECT_EQ(traj[0].t, 1403715523912143104LL);
  EXPECT_DOUBLE_EQ(traj[0].pose.p.y(), 2.0);
  EXPECT_DOUBLE_EQ(traj[0].pose.q.x(), 1.0);
  const std::string bad = write_temp("bad.csv", "1403715523912143104, 1.0, 2.0\n");
  EXPECT_NE(error_of([&] { read_trajectory(bad); }).find(bad + ":1: expected at least 8 columns"),
            std::string::npos);
}

TEST(TrajectoryIo, CovarianceSidecar) {
  const std::string path = write_temp("c.cov", "0.5 1 1 1 0.1 0.1 0.1\n");
  const CovarianceTable table = read_covariance_sidecar(path);
  ASSERT_EQ(table.count(500'000'000LL), 1u);
  EXPECT_DOUBLE_EQ(table.at(500'000'000LL)(3, 3), 0.1);
  const std::string negative = write_temp("n.cov", "0.5 1 1 -1 0.1 0.1 0.1\n");
  EXPECT_EQ(error_of([&] { read_covariance_sidecar(negative); }),
            negative + ":1: covariance is not positive definite");
  std::vector<Matrix6d> covs = {Matrix6d::Identity() * 0.25};
  covs[0](0, 1) = covs[0](1, 0) = 0.01;
  const std::string out = test::temp_path("w.cov");
  write_covariance_sidecar(out, {42}, covs);
  EXPECT_LT((read_covariance_sidecar(out).at(42) - covs[0]).norm(), 1e-12);
}

// A joint tag fix's covariance spans seven decades (stage 1 of the weights
// study: eigenvalues 1e-9 to 1.4e-2); written to the stream's 6 digits its
// smallest eigenvalue came back negative and fuse refused the file.
TEST(TrajectoryIo, NearlySingularCovarianceLinesReadBackPositiveDefinite) {
  Eigen::Matrix<double, 6, 1> eigenvalues;
  eigenvalues << 1.4e-2, 7e-3, 9.6e-5, 3.3e-6, 1.4e-9, 1.1e-9;
  // An orthonormal basis that mixes every axis: each entry a sum of decades.
  Matrix6d mixing;
  for (int i = 0; i < 36; ++i) mixing(i / 6, i % 6) = std::sin(7.0 * i + 1.0);
  const Eigen::HouseholderQR<Matrix6d> qr(mixing);
  const Matrix6d Q = qr.householderQ();
  const Matrix6d covariance = Q * eigenvalues.asDiagonal() * Q.transpose();
  const std::string path = test::temp_path("singular.cov");
  {
    std::ofstream out(path);
    write_covariance_line(out, 1'700'000'050'333'333'333LL, covariance);
  }
  const CovarianceTable table = read_covariance_sidecar(path);  // throws if not PD
  ASSERT_EQ(table.count(1'700'000'050'333'333'333LL), 1u);
  // 12 significant digits: each entry to 5e-13 of its size.
  EXPECT_LT((table.at(1'700'000'050'333'333'333LL) - covariance).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(TrajectoryIo, WriterFlushesEachLine) {
  const std::string path = test::temp_path("stream.tum");
  TumWriter writer(path);
  writer.write(1'000'000'000, Pose());
  // Readable before the writer is closed: a run stopped here keeps its poses.
  EXPECT_EQ(read_tum(path).size(), 1u);
}

// Every output is checked: a write to a full disk is an Error naming the
// file, whether by a C++ stream, a C stream or a TUM writer.
TEST(OutputFile, AFailedWriteNamesTheFile) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  std::ofstream out = open_output("/dev/full");
  out << "0 1 2 3\n";
  EXPECT_EQ(test::error_of([&] { check_output(out, "/dev/full"); }),
            "/dev/full: write failed (No space left on device)");
  EXPECT_THROW(write_output_file("/dev/full", "{}\n"), Error);
  TumWriter tum("/dev/full");
  EXPECT_EQ(test::error_of([&] { tum.write(1, Pose()); }),
            "/dev/full: write failed (No space left on device)");
  EXPECT_NE(test::error_of([] {
              open_output("/nonexistent/dir/x.csv");
            }).find("/nonexistent/dir/x.csv: cannot open for writing"),
            std::string::npos);
  const std::string fine = test::temp_path("fine.txt");
  write_output_file(fine, "ok\n");
  std::ifstream back(fine);
  std::string line;
  EXPECT_TRUE(std::getline(back, line) && line == "ok");
}

}  // namespace
}  // namespace fmc
