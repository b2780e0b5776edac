// perfuse/base/quantile.h — the one order statistic behind medians, percentiles and white points.
//
// quantile(values, q): the element of rank min(n − 1, floor(q · n)) of the values (0 <= q <= 1), found
// by std::nth_element on the caller's copy; NaN for no values. Callers pass finite values only.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace perfuse {

template <class T>
T quantile(std::vector<T> values, double q) {
  if (values.empty()) return std::numeric_limits<T>::quiet_NaN();
  const double rank = std::floor(std::clamp(q, 0.0, 1.0) * double(values.size()));
  const std::size_t k = std::min(values.size() - 1, static_cast<std::size_t>(rank));
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
  return values[k];
}

}  // namespace perfuse
