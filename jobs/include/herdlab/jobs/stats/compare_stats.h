// Statistics for comparing two samples of trials (GET /compare): the success rate with a
// 95 % Wilson score interval, the median completion time with a percentile-bootstrap 95 %
// interval, and a two-sided Mann-Whitney U test of completion times. A trial that never
// completed counts as +infinity throughout (std::nullopt in the inputs).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace herdlab::jobs {

struct Interval {
  double low = 0, high = 0;
};

// Wilson score interval for a proportion p_hat out of n trials at z (1.96: 95 %). With 0/1
// outcomes p_hat = successes / n is the classic interval; for a mean of fractions in
// [0, 1] it is conservative, as the variance of such a variable is at most p(1 - p).
// n = 0 gives [0, 1].
Interval wilsonInterval(double p_hat, int n, double z = 1.959963984540054);

// The median of `completion` (quantileWithNever(…, 0.5)) and its percentile-bootstrap
// interval: `resamples` resamples with replacement drawn from a generator seeded with
// `seed` (so the same trials give the same interval), the 2.5 % and 97.5 % quantiles of
// their medians. An end that falls among "never" is nullopt.
struct MedianInterval {
  std::optional<double> median, low, high;
};
MedianInterval bootstrapMedian(const std::vector<std::optional<double>>& completion, int resamples = 2000,
                               std::uint64_t seed = 20240607);

// The median's distribution-free 95 % interval from order statistics: with the trials
// sorted ("never" last), the j-th and k-th, j = floor((n - z sqrt(n)) / 2) and
// k = ceil(1 + (n + z sqrt(n)) / 2) (1-based; the ranks between which the median lies with
// probability 95 % whatever the distribution, to the normal approximation of the binomial).
// O(n): no resampling. An end among "never" is nullopt.
MedianInterval orderStatisticMedian(const std::vector<std::optional<double>>& completion, double z = 1.959963984540054);

// The interval the results give: the bootstrap up to kBootstrapMaxTrials trials, the order
// statistics beyond, where the two agree to within a few ranks. (2,000 resamples of n are
// 2,000 n draws: 5,000 trials took 0.53 s a side, 10^5 13.8 s, 10^6 175 s; the order
// statistics of 10^6, 83 ms: build/bench/bench_stats.)
inline constexpr std::size_t kBootstrapMaxTrials = 2000;
MedianInterval medianInterval(const std::vector<std::optional<double>>& completion);

// The percentile-bootstrap 95 % interval of the mean of `values` (as bootstrapMedian:
// `resamples` resamples from a generator seeded with `seed`). Empty values give [0, 0].
Interval bootstrapMean(const std::vector<double>& values, int resamples = 2000, std::uint64_t seed = 20240607);

// Two-sided Mann-Whitney U test of x against y. u is U of x: the number of pairs (x_i, y_j)
// with x_i > y_j plus half the ties. Exact (the permutation distribution of U) when there
// are no ties and both samples have at most 25 values; otherwise the normal approximation
// with the tie correction of the variance and a continuity correction of 0.5. p is 1 when
// every value is tied; nullopt u and p when a sample is empty.
struct MannWhitney {
  std::optional<double> u, p;
  std::string method;  // "exact" or "normal"
};
MannWhitney mannWhitney(const std::vector<std::optional<double>>& x, const std::vector<std::optional<double>>& y);

// Holm's step-down adjustment of p-values for the family of tests given (nullopt: no test,
// left out of the family and of the answer): the k-th smallest of m is multiplied by
// m - k + 1, then made non-decreasing in that order and capped at 1. Controls the
// family-wise error rate at any alpha without assuming independence.
std::vector<std::optional<double>> holmAdjust(const std::vector<std::optional<double>>& p);

}  // namespace herdlab::jobs
