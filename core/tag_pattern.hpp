// A square fiducial's printed pattern as a grid of cells x cells (tag36h11:
// 10, the 8-cell black square of edge `size` inside a one-cell white border),
// row 0 at the top, and its box-filtered brightness (what a pixel whose
// footprint on the tag is a box integrates). In the tag frame (x right, y up,
// origin at the centre) the cell of a point is col = floor((x + half) / cell),
// row = floor((half - y) / cell), cell = size / (cells - 2), half = cells * cell / 2.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace fmc {

struct TagPattern {
  int cells = 0;
  std::vector<std::uint8_t> white;  // cells * cells, row-major, 1 = white

  bool is_white(int row, int col) const {
    return white[static_cast<std::size_t>(row * cells + col)] != 0;
  }

  // Fraction of white in the box [x - hx, x + hx] x [y - hy, y + hy] (tag
  // frame, metres) of a tag of black-square edge size_m; outside the grid the
  // tag is white (the bundle's plate). It is continuous and piecewise
  // bilinear in (x, y); `gradient` (optional) gets d/dx, d/dy, which exist
  // wherever a box edge is not exactly on a cell edge.
  double box_filtered(double x, double y, double hx, double hy, double size_m,
                      Eigen::Vector2d* gradient = nullptr) const {
    const double cell = size_m / (cells - 2);
    const double half = 0.5 * cells * cell;
    const double x0 = x - hx, x1 = x + hx, y0 = y - hy, y1 = y + hy;
    // Cell indices, clamped before the cast (a grazing ray lands far away).
    const auto index = [&](double t) {
      return static_cast<int>(std::floor(std::clamp(t / cell, -1.0, cells + 1.0)));
    };
    const int c0 = std::max(0, index(x0 + half)), c1 = std::min(cells - 1, index(x1 + half));
    const int r0 = std::max(0, index(half - y1)), r1 = std::min(cells - 1, index(half - y0));
    // Black area in the box and its derivatives: each black cell adds the
    // product of the overlaps along x and y; an overlap's derivative is +1
    // where the box's leading edge is inside the cell, -1 for the trailing one.
    double black = 0.0, d_black_dx = 0.0, d_black_dy = 0.0;
    for (int r = r0; r <= r1; ++r) {
      const double top = half - r * cell, bottom = top - cell;
      const double oy = std::min(y1, top) - std::max(y0, bottom);
      if (!(oy > 0.0)) continue;
      const double doy = (y1 < top ? 1.0 : 0.0) - (y0 > bottom ? 1.0 : 0.0);
      for (int c = c0; c <= c1; ++c) {
        if (is_white(r, c)) continue;
        const double left = -half + c * cell, right = left + cell;
        const double ox = std::min(x1, right) - std::max(x0, left);
        if (!(ox > 0.0)) continue;
        const double dox = (x1 < right ? 1.0 : 0.0) - (x0 > left ? 1.0 : 0.0);
        black += ox * oy;
        d_black_dx += dox * oy;
        d_black_dy += ox * doy;
      }
    }
    const double area = 4.0 * hx * hy;
    if (gradient != nullptr) *gradient = Eigen::Vector2d(-d_black_dx / area, -d_black_dy / area);
    return 1.0 - black / area;
  }
};

}  // namespace fmc
