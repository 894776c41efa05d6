// Linear interpolation along an ascending axis, for the reference table and the
// calibration's factors.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace herdlab::jobs::estimate_detail {

// Where x falls on an ascending axis (of ints or doubles): the segment [i, i + 1] and the
// weight of i + 1, extrapolating linearly past either end.
template <typename T>
std::pair<std::size_t, double> segment(const std::vector<T>& axis, double x) {
  if (axis.size() < 2) return {0, 0.0};
  const auto at = [&](std::size_t k) { return static_cast<double>(axis[k]); };
  std::size_t i = 0;
  while (i + 2 < axis.size() && x > at(i + 1)) ++i;
  return {i, (x - at(i)) / (at(i + 1) - at(i))};
}

// The reference cost of one table point after `duration` simulated seconds: linear
// between checkpoints, proportional below the first, at the last segment's rate beyond.

}  // namespace herdlab::jobs::estimate_detail
