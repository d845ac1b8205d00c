// The sub-pixel edge refinement on synthetic tags drawn through a known
// homography (box-filtered by 8x8 samples per pixel, no noise): corners
// started off the truth come back to it.
#include "frontends/tag_edge_refiner.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "frontends/tag36h11_pattern.hpp"

namespace fmc {
namespace {

struct SyntheticTag {
  cv::Mat image;
  std::array<Eigen::Vector2d, 4> corners;  // truth, pixels (centres at integers)
};

// Tag `id` whose black square has corners (-4,-4) .. (-4,4) cells (our order)
// mapped by H (cells -> pixels), on a white plate; grey 20 (black) / 220.
SyntheticTag draw_tag(int id, const Eigen::Matrix3d& H, int width, int height) {
  const TagPattern pattern = tag36h11_pattern(id);
  const Eigen::Matrix3d H_inv = H.inverse();
  SyntheticTag out;
  out.image = cv::Mat(height, width, CV_8UC1);
  constexpr int kSub = 8;
  const double half = 0.5 * pattern.cells;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      double white = 0.0;
      for (int i = 0; i < kSub; ++i) {
        for (int j = 0; j < kSub; ++j) {
          // Pixel (u, v) covers [u - 0.5, u + 0.5] x [v - 0.5, v + 0.5].
          const Eigen::Vector3d p(u - 0.5 + (j + 0.5) / kSub, v - 0.5 + (i + 0.5) / kSub, 1.0);
          const Eigen::Vector3d q = H_inv * p;
          const double x = q.x() / q.z(), y = q.y() / q.z();
          const int col = static_cast<int>(std::floor(x + half));
          const int row = static_cast<int>(std::floor(half - y));
          const bool inside = col >= 0 && row >= 0 && col < pattern.cells && row < pattern.cells;
          white += !inside || pattern.is_white(row, col) ? 1.0 : 0.0;
        }
      }
      out.image.at<unsigned char>(v, u) =
          static_cast<unsigned char>(std::lround(20.0 + 200.0 * white / (kSub * kSub)));
    }
  }
  const double corner_cells[4][2] = {{-4, -4}, {4, -4}, {4, 4}, {-4, 4}};
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector3d p = H * Eigen::Vector3d(corner_cells[k][0], corner_cells[k][1], 1.0);
    out.corners[k] = p.head<2>() / p.z();
  }
  return out;
}

// Cells -> pixels: `cell_px` per cell, rotated by `angle`, y down in the image,
// a mild perspective, centred at (cx, cy).
Eigen::Matrix3d tag_homography(double cell_px, double angle, double cx, double cy) {
  Eigen::Matrix3d H;
  const double c = std::cos(angle) * cell_px, s = std::sin(angle) * cell_px;
  H << c, s, cx, s, -c, cy, 0.004, -0.003, 1.0;
  return H;
}

double max_corner_error(const std::array<Eigen::Vector2d, 4>& a,
                        const std::array<Eigen::Vector2d, 4>& b) {
  double worst = 0.0;
  for (std::size_t k = 0; k < 4; ++k) worst = std::max(worst, (a[k] - b[k]).norm());
  return worst;
}

// Started 0.36 px off (0.3 outwards, 0.2 sideways; libapriltag's error is
// about half that), the corners come back to within 0.08 px, a fifth of the
// start. Without noise what is left comes from the start: the edge points sit
// where the start quad puts them, and a one-cell stripe's width (from the
// start quad's homography) is off by up to the start's error over 8 cells,
// half of which moves the edge. Measured: 0.04-0.06 px with the pattern, 0.07
// px without it at 2 px cells (a white data cell leaks into the narrow window).
TEST(TagEdgeRefiner, PerturbedCornersReturnToTheTruth) {
  for (const int id : {0, 7, 300}) {
    for (const double cell_px : {2.0, 6.0}) {
      const double size = 12.0 * cell_px;
      const SyntheticTag tag = draw_tag(id, tag_homography(cell_px, 0.35, size, size),
                                        static_cast<int>(2 * size), static_cast<int>(2 * size));
      std::array<Eigen::Vector2d, 4> start = tag.corners;
      const Eigen::Vector2d centre = 0.25 * (start[0] + start[1] + start[2] + start[3]);
      for (auto& c : start) {
        const Eigen::Vector2d out = (c - centre).normalized();
        c += 0.3 * out + 0.2 * Eigen::Vector2d(-out.y(), out.x());
      }
      std::array<Eigen::Vector2d, 4> refined = start;
      const TagPattern pattern = tag36h11_pattern(id);
      ASSERT_TRUE(refine_tag_edges(tag.image, &refined, &pattern)) << id << ", " << cell_px;
      EXPECT_LT(max_corner_error(refined, tag.corners), 0.08)
          << "id " << id << ", " << cell_px << " px cells: " << max_corner_error(start, tag.corners)
          << " px before";
      // Without the pattern (every point in the narrow window) as well.
      refined = start;
      ASSERT_TRUE(refine_tag_edges(tag.image, &refined));
      EXPECT_LT(max_corner_error(refined, tag.corners), 0.08) << id << ", " << cell_px;
    }
  }
}

TEST(TagEdgeRefiner, AQuadOffTheTagIsLeftAlone) {
  // A flat image: no edge anywhere, the corners stay as they were.
  const cv::Mat flat(80, 80, CV_8UC1, cv::Scalar(128));
  std::array<Eigen::Vector2d, 4> corners = {Eigen::Vector2d(20, 60), Eigen::Vector2d(60, 60),
                                            Eigen::Vector2d(60, 20), Eigen::Vector2d(20, 20)};
  const auto before = corners;
  EXPECT_FALSE(refine_tag_edges(flat, &corners));
  EXPECT_EQ(max_corner_error(corners, before), 0.0);
  // A quad reaching past the image border: left alone, no read outside.
  std::array<Eigen::Vector2d, 4> outside = {Eigen::Vector2d(-10, 60), Eigen::Vector2d(60, 60),
                                            Eigen::Vector2d(60, -10), Eigen::Vector2d(-10, -10)};
  const auto outside_before = outside;
  EXPECT_FALSE(refine_tag_edges(flat, &outside));
  EXPECT_EQ(max_corner_error(outside, outside_before), 0.0);
}

}  // namespace
}  // namespace fmc
