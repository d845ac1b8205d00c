// The k-th smallest of an array of floats (std::nth_element's values[k]) by a
// radix select on the floats' order-preserving bit patterns: counting is
// branch-free, where nth_element's partitions mispredict on about half of
// their comparisons (a corner cell's median response: 4200 values).
#pragma once

#include <cstddef>

namespace fmc {

// values[0..n) are not changed; 0 <= k < n; no NaN among them. Equal to
// the value std::nth_element puts at k (-0.0 counts below +0.0, which
// compare equal).
float kth_smallest(const float* values, std::size_t n, std::size_t k);

}  // namespace fmc
