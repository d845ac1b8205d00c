// A square fiducial's printed pattern as a grid of cells x cells (tag36h11:
// 10, the 8-cell black square of edge `size` inside a one-cell white border),
// row 0 at the top, and its box-filtered brightness (what a pixel whose
// footprint on the tag is a box integrates). In the tag frame (x right, y up,
// origin at the centre) the cell of a point is col = floor((x + half) / cell),
// row = floor((half - y) / cell), cell = size / (cells - 2), half = cells * cell / 2.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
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
  // tag is white (the bundle's plate). T: double or a ceres::Jet in x and y;
  // it is continuous and piecewise bilinear in (x, y), so derivatives exist
  // wherever a box edge is not exactly on a cell edge.
  template <typename T>
  T box_filtered(const T& x, const T& y, double hx, double hy, double size_m) const {
    const double cell = size_m / (cells - 2);
    const double half = 0.5 * cells * cell;
    const T x0 = x - hx, x1 = x + hx, y0 = y - hy, y1 = y + hy;
    const auto value = [](const T& v) {
      if constexpr (std::is_same_v<T, double>) {
        return v;
      } else {
        return v.a;
      }
    };
    const int c0 = static_cast<int>(std::floor((value(x0) + half) / cell));
    const int c1 = static_cast<int>(std::floor((value(x1) + half) / cell));
    const int r0 = static_cast<int>(std::floor((half - value(y1)) / cell));
    const int r1 = static_cast<int>(std::floor((half - value(y0)) / cell));
    T black(0.0);  // black area; white = box area - black
    for (int r = std::max(r0, 0); r <= std::min(r1, cells - 1); ++r) {
      const double top = half - r * cell, bottom = top - cell;
      const T oy = min_of(y1, top) - max_of(y0, bottom);
      if (!(value(oy) > 0.0)) continue;
      for (int c = std::max(c0, 0); c <= std::min(c1, cells - 1); ++c) {
        if (is_white(r, c)) continue;
        const double left = -half + c * cell, right = left + cell;
        const T ox = min_of(x1, right) - max_of(x0, left);
        if (value(ox) > 0.0) black += ox * oy;
      }
    }
    return T(1.0) - black / (4.0 * hx * hy);
  }

 private:
  template <typename T>
  static T min_of(const T& a, double b) {
    return a < T(b) ? a : T(b);
  }
  template <typename T>
  static T max_of(const T& a, double b) {
    return a > T(b) ? a : T(b);
  }
};

}  // namespace fmc
