#include "herdlab/jobs/stats/compare_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "herdlab/jobs/stats/stats.h"

namespace herdlab::jobs {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<double> withInfinity(const std::vector<std::optional<double>>& values) {
  std::vector<double> v;
  v.reserve(values.size());
  for (const auto& x : values) v.push_back(x ? *x : kInf);
  return v;
}

// The number of arrangements of m x's and n y's with U = u, for every u (no ties):
// f(m, n, u) = f(m - 1, n, u - n) + f(m, n - 1, u).
std::vector<double> exactUDistribution(int m, int n) {
  // rows over n' = 0..n for the current m'
  std::vector<std::vector<double>> prev(n + 1), cur(n + 1);
  for (int j = 0; j <= n; ++j) prev[j] = {1.0};  // m' = 0: U = 0 only
  for (int i = 1; i <= m; ++i) {
    cur[0] = {1.0};  // n' = 0: U = 0 only
    for (int j = 1; j <= n; ++j) {
      std::vector<double> f(static_cast<std::size_t>(i * j + 1), 0.0);
      for (std::size_t u = 0; u < cur[j - 1].size(); ++u) f[u] += cur[j - 1][u];  // the largest is a y
      for (std::size_t u = 0; u < prev[j].size(); ++u) f[u + j] += prev[j][u];   // the largest is an x: above all j y's
      cur[j] = std::move(f);
    }
    std::swap(prev, cur);
  }
  return prev[n];
}
}  // namespace

Interval wilsonInterval(double p_hat, int n, double z) {
  if (n <= 0) return {0, 1};
  const double nn = n, z2 = z * z;
  const double denom = 1 + z2 / nn;
  const double centre = (p_hat + z2 / (2 * nn)) / denom;
  const double half = z / denom * std::sqrt(std::max(0.0, p_hat * (1 - p_hat) / nn + z2 / (4 * nn * nn)));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

MedianInterval bootstrapMedian(const std::vector<std::optional<double>>& completion, int resamples, std::uint64_t seed) {
  MedianInterval out;
  if (completion.empty()) return out;
  out.median = quantileWithNever(completion, 0.5);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, completion.size() - 1);
  std::vector<std::optional<double>> sample(completion.size());
  std::vector<double> medians;  // +infinity: that resample's median is "never"
  medians.reserve(static_cast<std::size_t>(std::max(1, resamples)));
  for (int b = 0; b < std::max(1, resamples); ++b) {
    for (auto& s : sample) s = completion[pick(rng)];
    medians.push_back(quantileWithNever(sample, 0.5).value_or(kInf));
  }
  std::sort(medians.begin(), medians.end());
  // linear interpolation between order statistics; "never" when it touches one
  auto at = [&](double q) -> std::optional<double> {
    const double pos = q * static_cast<double>(medians.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos)), hi = static_cast<std::size_t>(std::ceil(pos));
    if (!std::isfinite(medians[hi])) return std::nullopt;
    return medians[lo] + (pos - static_cast<double>(lo)) * (medians[hi] - medians[lo]);
  };
  out.low = at(0.025);
  out.high = at(0.975);
  return out;
}

MedianInterval orderStatisticMedian(const std::vector<std::optional<double>>& completion, double z) {
  MedianInterval out;
  if (completion.empty()) return out;
  out.median = quantileWithNever(completion, 0.5);
  const double n = static_cast<double>(completion.size());
  // 1-based ranks, clamped to the sample
  const auto j = static_cast<std::size_t>(std::clamp(std::floor((n - z * std::sqrt(n)) / 2), 1.0, n));
  const auto k = static_cast<std::size_t>(std::clamp(std::ceil(1 + (n + z * std::sqrt(n)) / 2), 1.0, n));
  std::vector<double> sorted;
  sorted.reserve(completion.size());
  for (const auto& t : completion) sorted.push_back(t.value_or(kInf));
  auto rank = [&](std::size_t r) -> std::optional<double> {
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(r - 1), sorted.end());
    const double v = sorted[r - 1];
    return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
  };
  out.low = rank(j);
  out.high = rank(k);
  return out;
}

MedianInterval medianInterval(const std::vector<std::optional<double>>& completion) {
  return completion.size() <= kBootstrapMaxTrials ? bootstrapMedian(completion) : orderStatisticMedian(completion);
}

Interval bootstrapMean(const std::vector<double>& values, int resamples, std::uint64_t seed) {
  if (values.empty()) return {};
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, values.size() - 1);
  std::vector<std::optional<double>> means;
  means.reserve(static_cast<std::size_t>(std::max(1, resamples)));
  for (int b = 0; b < std::max(1, resamples); ++b) {
    double sum = 0;
    for (std::size_t i = 0; i < values.size(); ++i) sum += values[pick(rng)];
    means.push_back(sum / static_cast<double>(values.size()));
  }
  return {quantileWithNever(means, 0.025).value_or(0), quantileWithNever(means, 0.975).value_or(0)};
}

MannWhitney mannWhitney(const std::vector<std::optional<double>>& x, const std::vector<std::optional<double>>& y) {
  MannWhitney out;
  const std::size_t n1 = x.size(), n2 = y.size();
  if (n1 == 0 || n2 == 0) return out;
  struct Item {
    double v;
    bool first;
  };
  std::vector<Item> all;
  for (double v : withInfinity(x)) all.push_back({v, true});
  for (double v : withInfinity(y)) all.push_back({v, false});
  std::sort(all.begin(), all.end(), [](const Item& a, const Item& b) { return a.v < b.v; });
  const double n = static_cast<double>(all.size());
  double r1 = 0, tie_sum = 0;
  bool ties = false;
  for (std::size_t i = 0; i < all.size();) {
    std::size_t j = i;
    while (j < all.size() && all[j].v == all[i].v) ++j;  // +infinity equals +infinity
    const double t = static_cast<double>(j - i);
    const double rank = (static_cast<double>(i + 1) + static_cast<double>(j)) / 2;  // average of ranks i+1 .. j
    for (std::size_t k = i; k < j; ++k)
      if (all[k].first) r1 += rank;
    if (t > 1) {
      ties = true;
      tie_sum += t * t * t - t;
    }
    i = j;
  }
  const double m1 = static_cast<double>(n1), m2 = static_cast<double>(n2);
  const double u = r1 - m1 * (m1 + 1) / 2;
  out.u = u;
  if (!ties && n1 <= 25 && n2 <= 25) {
    const std::vector<double> f = exactUDistribution(static_cast<int>(n1), static_cast<int>(n2));
    double total = 0, below = 0, above = 0;
    const auto ui = static_cast<std::size_t>(std::llround(u));
    for (std::size_t k = 0; k < f.size(); ++k) {
      total += f[k];
      if (k <= ui) below += f[k];
      if (k >= ui) above += f[k];
    }
    out.p = std::min(1.0, 2 * std::min(below, above) / total);
    out.method = "exact";
    return out;
  }
  out.method = "normal";
  const double var = m1 * m2 / 12 * ((n + 1) - tie_sum / (n * (n - 1)));
  if (var <= 0) {
    out.p = 1.0;
    return out;
  }
  const double z = std::max(0.0, std::abs(u - m1 * m2 / 2) - 0.5) / std::sqrt(var);
  out.p = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return out;
}

std::vector<std::optional<double>> holmAdjust(const std::vector<std::optional<double>>& p) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p[i]) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return *p[a] < *p[b]; });
  std::vector<std::optional<double>> out(p.size());
  const double m = static_cast<double>(order.size());
  double running = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    running = std::max(running, std::min(1.0, (m - static_cast<double>(k)) * *p[order[k]]));
    out[order[k]] = running;
  }
  return out;
}

}  // namespace herdlab::jobs
