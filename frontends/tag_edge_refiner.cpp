#include "frontends/tag_edge_refiner.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace fmc {
namespace {

// Bilinear read of `image` (pixel centres at integers); nullopt outside.
std::optional<double> bilinear(const cv::Mat& image, const Eigen::Vector2d& p) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y());
  const int x = static_cast<int>(fx), y = static_cast<int>(fy);
  if (x < 0 || y < 0 || x + 1 >= image.cols || y + 1 >= image.rows) return std::nullopt;
  const double ax = p.x() - fx, ay = p.y() - fy;
  const auto* r0 = image.ptr<unsigned char>(y);
  const auto* r1 = image.ptr<unsigned char>(y + 1);
  return (1.0 - ay) * ((1.0 - ax) * r0[x] + ax * r0[x + 1]) +
         ay * ((1.0 - ax) * r1[x] + ax * r1[x + 1]);
}

constexpr double kStep = 0.125;       // px between profile samples
constexpr double kMinContrast = 8.0;  // grey levels across a profile

struct Line {
  Eigen::Vector2d point;
  Eigen::Vector2d direction;  // unit
};

// Where the profile across the edge at `p` (normal `n`, black inside) has the
// centroid of its black-to-white gradient, as an offset along n.
std::optional<double> edge_offset(const cv::Mat& image, const Eigen::Vector2d& p,
                                  const Eigen::Vector2d& n, double window_px) {
  constexpr int kLag = 2;  // gradient over +-kLag samples (+-0.25 px)
  const int half = static_cast<int>(std::ceil(window_px / kStep));
  double offset = 0.0;
  std::vector<double> profile(static_cast<std::size_t>(2 * (half + kLag) + 1));
  for (int iteration = 0; iteration < 4; ++iteration) {
    for (int j = -half - kLag; j <= half + kLag; ++j) {
      const auto v = bilinear(image, p + (offset + j * kStep) * n);
      if (!v) return std::nullopt;
      profile[static_cast<std::size_t>(j + half + kLag)] = *v;
    }
    double weight = 0.0, moment = 0.0;
    for (int j = -half; j <= half; ++j) {
      const std::size_t i = static_cast<std::size_t>(j + half + kLag);
      const double g = std::max(0.0, profile[i + kLag] - profile[i - kLag]);
      weight += g;
      moment += g * j * kStep;
    }
    const double contrast = profile.back() - profile.front();
    if (!(weight > 0.0) || contrast < kMinContrast) return std::nullopt;
    const double shift = moment / weight;
    offset += shift;
    if (std::abs(offset) > window_px) return std::nullopt;
    if (std::abs(shift) < 0.005) break;
  }
  return offset;
}

// Where the edge at `p` lies when the black is a stripe one cell (`cell_px`)
// wide with white on both sides (a white data cell inside the border): the
// stripe's dip is symmetric about its centre whatever the blur, so the edge is
// half a cell outwards of the point where the dip's first moment over a
// window of +-`window_px` vanishes (the white level drops out there).
std::optional<double> stripe_edge_offset(const cv::Mat& image, const Eigen::Vector2d& p,
                                         const Eigen::Vector2d& n, double cell_px,
                                         double window_px) {
  const int half = static_cast<int>(std::ceil(window_px / kStep));
  double centre = -0.5 * cell_px;
  std::vector<double> profile(static_cast<std::size_t>(2 * half + 1));
  for (int iteration = 0; iteration < 6; ++iteration) {
    for (int j = -half; j <= half; ++j) {
      const auto v = bilinear(image, p + (centre + j * kStep) * n);
      if (!v) return std::nullopt;
      profile[static_cast<std::size_t>(j + half)] = *v;
    }
    const auto [lo, hi] = std::minmax_element(profile.begin(), profile.end());
    if (*hi - *lo < kMinContrast) return std::nullopt;
    double weight = 0.0, moment = 0.0;
    for (int j = -half; j <= half; ++j) {
      const double dip = *hi - profile[static_cast<std::size_t>(j + half)];
      weight += dip;
      moment += dip * j * kStep;
    }
    const double shift = moment / weight;
    centre += shift;
    if (std::abs(centre + 0.5 * cell_px) > 0.5 * cell_px) return std::nullopt;
    if (std::abs(shift) < 0.005) break;
  }
  return centre + 0.5 * cell_px;
}

// Total least-squares line through `points`.
Line fit_line(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& q : points) mean += q;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& q : points) scatter += (q - mean) * (q - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(scatter);
  return {mean, eigen.eigenvectors().col(1)};
}

std::optional<Eigen::Vector2d> intersect(const Line& a, const Line& b) {
  Eigen::Matrix2d A;
  A << a.direction, -b.direction;
  if (std::abs(A.determinant()) < 1e-6) return std::nullopt;
  const Eigen::Vector2d ab = A.colPivHouseholderQr().solve(b.point - a.point);
  return a.point + ab.x() * a.direction;
}

// What lies inside the border beside edge e at `along` cells (0-8) from its
// first corner (the data cells at along +- 0.3 cells).
enum class Inside { kBlack, kWhite, kMixed };

// Tag-frame corners in cells (black square +-4), our order; edges' inward normals.
constexpr double kCorner[4][2] = {{-4, -4}, {4, -4}, {4, 4}, {-4, 4}};
constexpr double kInward[4][2] = {{0, 1}, {-1, 0}, {0, -1}, {1, 0}};

Inside inside_border(const TagPattern& pattern, std::size_t e, double along) {
  const double half = 0.5 * pattern.cells;
  const std::size_t f = (e + 1) % 4;
  int white = 0;
  for (const double du : {-0.3, 0.3}) {
    const double u = (along + du) / 8.0;
    const double x = kCorner[e][0] + u * (kCorner[f][0] - kCorner[e][0]) + 1.5 * kInward[e][0];
    const double y = kCorner[e][1] + u * (kCorner[f][1] - kCorner[e][1]) + 1.5 * kInward[e][1];
    const int col = static_cast<int>(std::floor(x + half));
    const int row = static_cast<int>(std::floor(half - y));
    if (col < 0 || row < 0 || col >= pattern.cells || row >= pattern.cells) return Inside::kMixed;
    white += pattern.is_white(row, col) ? 1 : 0;
  }
  return white == 0 ? Inside::kBlack : white == 2 ? Inside::kWhite : Inside::kMixed;
}

// The homography from the tag plane in cells (kCorner) to the pixels `c`.
Eigen::Matrix3d square_homography(const std::array<Eigen::Vector2d, 4>& c) {
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> rhs;
  for (int k = 0; k < 4; ++k) {
    const double x = kCorner[k][0], y = kCorner[k][1];
    const double u = c[static_cast<std::size_t>(k)].x(), v = c[static_cast<std::size_t>(k)].y();
    A.row(2 * k) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    A.row(2 * k + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    rhs(2 * k) = u;
    rhs(2 * k + 1) = v;
  }
  const Eigen::Matrix<double, 8, 1> h = A.fullPivLu().solve(rhs);
  Eigen::Matrix3d H;
  H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
  return H;
}

Eigen::Vector2d apply(const Eigen::Matrix3d& H, double x, double y) {
  const Eigen::Vector3d p = H * Eigen::Vector3d(x, y, 1.0);
  return p.head<2>() / p.z();
}

// Edge points of edge e at `step_px` a cell away from its corners (where the
// other edges do not blur in). Without a pattern each is the gradient's
// centroid in the narrow window; with it, in the wide window where the black
// runs two cells deep, and the stripe's centre where a white data cell makes
// the border a one-cell stripe.
std::vector<Eigen::Vector2d> edge_points(const cv::Mat& mono8,
                                         const std::array<Eigen::Vector2d, 4>& c,
                                         const Eigen::Matrix3d& H, std::size_t e,
                                         const TagPattern* pattern,
                                         const TagEdgeRefinerSettings& settings) {
  const Eigen::Vector2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  const Eigen::Vector2d a = c[e], b = c[(e + 1) % 4];
  const double length = (b - a).norm();
  if (!(length > settings.cells)) return {};  // under a pixel per cell: nothing to fit
  const double cell = length / settings.cells;
  const Eigen::Vector2d t = (b - a) / length;
  Eigen::Vector2d n(-t.y(), t.x());
  if (n.dot(0.5 * (a + b) - centre) < 0.0) n = -n;  // outwards: black to white
  // The border's width across this edge is a cell of the adjacent edges
  // (foreshortened views shrink it, not this edge's own cells).
  const double across_cell =
      std::min((a - c[(e + 3) % 4]).norm(), (c[(e + 2) % 4] - b).norm()) / settings.cells;
  // A wide window where the black runs two cells deep, a narrow one elsewhere.
  const auto clamp_window = [&](double cells) {
    return std::clamp(cells * across_cell, settings.min_window_px, settings.max_window_px);
  };
  const double narrow = clamp_window(settings.window_cells);
  const double wide = clamp_window(settings.deep_window_cells);
  const std::size_t f = (e + 1) % 4;
  std::vector<Eigen::Vector2d> points;
  for (double s = cell; s <= length - cell; s += settings.step_px) {
    const Eigen::Vector2d p = a + s * t;
    // The border's width in pixels here, through the quad's homography.
    const auto stripe_width = [&] {
      const double u = s / length;
      const double x = kCorner[e][0] + u * (kCorner[f][0] - kCorner[e][0]);
      const double y = kCorner[e][1] + u * (kCorner[f][1] - kCorner[e][1]);
      return std::abs((apply(H, x + kInward[e][0], y + kInward[e][1]) - apply(H, x, y)).dot(n));
    };
    std::optional<double> offset;
    if (!pattern) {
      offset = edge_offset(mono8, p, n, narrow);
    } else {
      switch (inside_border(*pattern, e, s / cell)) {
        case Inside::kBlack:
          offset = edge_offset(mono8, p, n, wide);
          break;
        case Inside::kWhite: {  // the border is a one-cell stripe here
          const double width = stripe_width();
          offset = stripe_edge_offset(mono8, p, n, width, settings.stripe_window_cells * width);
          break;
        }
        case Inside::kMixed:  // a data cell's edge beside: neither model holds
          break;
      }
    }
    if (offset) points.push_back(p + *offset * n);
  }
  return points;
}

// The edges fitted from the quad `c`; nullopt when an edge does not fit.
std::optional<std::array<Eigen::Vector2d, 4>> refine_once(const cv::Mat& mono8,
                                                          const std::array<Eigen::Vector2d, 4>& c,
                                                          const TagPattern* pattern,
                                                          const TagEdgeRefinerSettings& settings) {
  const Eigen::Matrix3d H = square_homography(c);  // for the stripes' widths
  std::array<Line, 4> lines;
  for (std::size_t e = 0; e < 4; ++e) {  // edge e runs from corner e to corner e + 1
    const std::vector<Eigen::Vector2d> points = edge_points(mono8, c, H, e, pattern, settings);
    if (points.size() < 4) return std::nullopt;
    const Line line = fit_line(points);
    // One pass without the points far off the first fit (a data bit's edge).
    std::vector<Eigen::Vector2d> inliers;
    const Eigen::Vector2d normal(-line.direction.y(), line.direction.x());
    for (const auto& q : points) {
      if (std::abs((q - line.point).dot(normal)) < 0.3) inliers.push_back(q);
    }
    if (inliers.size() < 4) return std::nullopt;
    lines[e] = fit_line(inliers);
  }
  std::array<Eigen::Vector2d, 4> refined;
  for (std::size_t k = 0; k < 4; ++k) {
    const auto corner = intersect(lines[(k + 3) % 4], lines[k]);
    if (!corner) return std::nullopt;
    refined[k] = *corner;
  }
  return refined;
}

}  // namespace

bool refine_tag_edges(const cv::Mat& mono8, std::array<Eigen::Vector2d, 4>* corners,
                      const TagPattern* pattern, const TagEdgeRefinerSettings& settings) {
  const std::array<Eigen::Vector2d, 4>& start = *corners;
  // One pass: a second one from the refined corners measured worse on
  // rendered frames (5 m: 0.090 -> 0.099 px RMS).
  const auto refined = refine_once(mono8, start, pattern, settings);
  if (!refined) return false;
  const std::array<Eigen::Vector2d, 4>& c = *refined;
  for (std::size_t k = 0; k < 4; ++k) {
    const double cell = (start[(k + 1) % 4] - start[k]).norm() / settings.cells;
    if ((c[k] - start[k]).norm() > settings.max_shift_cells * cell) return false;
  }
  *corners = c;
  return true;
}

}  // namespace fmc
