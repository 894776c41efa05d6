#include "herdlab/jobs/stats/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace herdlab::jobs {

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const std::size_t mid = values.size() / 2;
  return values.size() % 2 ? values[mid] : (values[mid - 1] + values[mid]) / 2;
}

std::optional<double> quantileWithNever(std::vector<std::optional<double>> values, double q) {
  if (values.empty()) return std::nullopt;
  std::vector<double> v;
  v.reserve(values.size());
  for (const auto& x : values) v.push_back(x ? *x : std::numeric_limits<double>::infinity());
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = static_cast<std::size_t>(std::ceil(pos));
  if (!std::isfinite(v[lo])) return std::nullopt;
  // the upper neighbour never completed: with completion at most half, the median is
  // the last finite order statistic rather than "never"
  if (!std::isfinite(v[hi])) return v[lo];
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

CellStats cellStats(const std::vector<double>& success, const std::vector<std::optional<double>>& completion,
                    const std::vector<double>& fitness) {
  CellStats s;
  s.trials = static_cast<int>(success.size());
  if (s.trials == 0) return s;
  double sum = 0;
  for (double x : success) sum += x;
  s.mean_success = sum / s.trials;
  if (s.trials > 1) {
    double ss = 0;
    for (double x : success) ss += (x - s.mean_success) * (x - s.mean_success);
    s.std_success = std::sqrt(ss / (s.trials - 1));
  }
  for (const auto& c : completion) s.completed += c.has_value() ? 1 : 0;
  double fsum = 0;
  for (double f : fitness) fsum += f;
  s.mean_fitness = fitness.empty() ? 0 : fsum / static_cast<double>(fitness.size());
  s.completion_q1 = quantileWithNever(completion, 0.25);
  s.completion_median = quantileWithNever(completion, 0.5);
  s.completion_q3 = quantileWithNever(completion, 0.75);
  return s;
}

}  // namespace herdlab::jobs
