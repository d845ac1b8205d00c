// Slab test of a ray against an axis-aligned box, the renderer's innermost
// loop. The box is given relative to the ray's origin (lo = min - o, hi =
// max - o) with the ray's componentwise inverse direction; the answer is the
// entry distance and the axis and sign of the face entered (none from inside
// the box, or when the entry is beyond t_max). Two implementations that agree
// to the bit, NaNs included (tests/sim/ray_box_test.cpp): the scalar loop, the
// reference, and an SSE2 one without branches.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <utility>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace fmc {

[[gnu::always_inline]] inline bool ray_enters_box_scalar(const double* lo, const double* hi,
                                                         const Eigen::Vector3d& inv_d, double t_max,
                                                         double* t_hit, int* face_axis,
                                                         double* face_sign) {
  double t0 = 0.0, t1 = t_max;
  int axis = -1;
  double sign = 0.0;
  for (int i = 0; i < 3; ++i) {
    double a = lo[i] * inv_d[i], c = hi[i] * inv_d[i];
    double s = -1.0;
    if (a > c) {
      std::swap(a, c);
      s = 1.0;
    }
    if (a > t0) {
      t0 = a;
      axis = i;
      sign = s;
    }
    t1 = std::min(t1, c);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // inside the box
  *t_hit = t0;
  *face_axis = axis;
  *face_sign = sign;
  return true;
}

#if defined(__SSE2__)
[[gnu::always_inline]] inline bool ray_enters_box_sse2(const double* lo, const double* hi,
                                                       const Eigen::Vector3d& inv_d, double t_max,
                                                       double* t_hit, int* face_axis,
                                                       double* face_sign) {
  // The x and y slabs in one SSE2 lane pair, and no branch until the end
  // (they mispredicted from ray to ray). Each min/max below is the scalar
  // comparison it replaces, operand order included, so NaNs (0 * inf on a
  // slab's plane) go the same way: near = a > c ? c : a, far = a > c ? a : c,
  // t0 = near > t0 ? near : t0, t1 = far < t1 ? far : t1 (t0 only grows and t1
  // only shrinks, so one t0 > t1 test at the end is the per-slab test).
  const __m128d inv_xy = _mm_loadu_pd(inv_d.data());
  const __m128d a_xy = _mm_mul_pd(_mm_loadu_pd(lo), inv_xy);
  const __m128d c_xy = _mm_mul_pd(_mm_loadu_pd(hi), inv_xy);
  const __m128d inv_z = _mm_load_sd(inv_d.data() + 2);
  const __m128d a_z = _mm_mul_sd(_mm_load_sd(lo + 2), inv_z);
  const __m128d c_z = _mm_mul_sd(_mm_load_sd(hi + 2), inv_z);
  const __m128d near_xy = _mm_min_pd(c_xy, a_xy), far_xy = _mm_max_pd(a_xy, c_xy);
  const __m128d near_z = _mm_min_sd(c_z, a_z), far_z = _mm_max_sd(a_z, c_z);
  const __m128d near_y = _mm_unpackhi_pd(near_xy, near_xy);
  __m128d t0 = _mm_max_sd(near_xy, _mm_setzero_pd());
  t0 = _mm_max_sd(near_y, t0);
  t0 = _mm_max_sd(near_z, t0);
  __m128d t1 = _mm_min_sd(far_xy, _mm_set_sd(t_max));
  t1 = _mm_min_sd(_mm_unpackhi_pd(far_xy, far_xy), t1);
  t1 = _mm_min_sd(far_z, t1);
  const double entry = _mm_cvtsd_f64(t0);
  if (entry > _mm_cvtsd_f64(t1)) return false;
  // The face entered: the slab that raised t0 last (strictly), as the loop had it.
  const double near[3] = {_mm_cvtsd_f64(near_xy), _mm_cvtsd_f64(near_y), _mm_cvtsd_f64(near_z)};
  const double a[3] = {_mm_cvtsd_f64(a_xy), _mm_cvtsd_f64(_mm_unpackhi_pd(a_xy, a_xy)),
                       _mm_cvtsd_f64(a_z)};
  const double c[3] = {_mm_cvtsd_f64(c_xy), _mm_cvtsd_f64(_mm_unpackhi_pd(c_xy, c_xy)),
                       _mm_cvtsd_f64(c_z)};
  int axis = -1;
  double sign = 0.0, t = 0.0;
  for (int i = 0; i < 3; ++i) {
    if (near[i] > t) {
      t = near[i];
      axis = i;
      sign = a[i] > c[i] ? 1.0 : -1.0;
    }
  }
  if (axis < 0) return false;  // inside the box
  *t_hit = entry;
  *face_axis = axis;
  *face_sign = sign;
  return true;
}
#endif

[[gnu::always_inline]] inline bool ray_enters_box(const double* lo, const double* hi,
                                                  const Eigen::Vector3d& inv_d, double t_max,
                                                  double* t_hit, int* face_axis,
                                                  double* face_sign) {
#if defined(__SSE2__)
  return ray_enters_box_sse2(lo, hi, inv_d, t_max, t_hit, face_axis, face_sign);
#else
  return ray_enters_box_scalar(lo, hi, inv_d, t_max, t_hit, face_axis, face_sign);
#endif
}

}  // namespace fmc
