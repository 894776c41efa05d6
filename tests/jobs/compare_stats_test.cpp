// The comparison statistics of GET /compare against values worked out by hand (the
// arithmetic is in the comments) and against R's wilcox.test on its own example data.
#include "herdlab/jobs/stats/compare_stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace herdlab::jobs {
namespace {

constexpr auto never = std::nullopt;
using Times = std::vector<std::optional<double>>;

TEST(CompareStats, WilsonIntervalOfEightInTen) {
  // p = 0.8, n = 10, z = 1.96: centre (0.8 + 0.19208) / 1.38415 = 0.71675,
  // half 1.95996 / 1.38415 * sqrt(0.016 + 0.009604) = 0.22658
  const Interval w = wilsonInterval(0.8, 10);
  EXPECT_NEAR(w.low, 0.4902, 1e-4);
  EXPECT_NEAR(w.high, 0.9433, 1e-4);
}

TEST(CompareStats, WilsonIntervalAtTheEnds) {
  // 0 of 10: [0, z^2 / (n + z^2)] = [0, 3.8415 / 13.8415]
  const Interval none = wilsonInterval(0, 10);
  EXPECT_DOUBLE_EQ(none.low, 0);
  EXPECT_NEAR(none.high, 0.2775, 1e-4);
  const Interval all = wilsonInterval(1, 10);
  EXPECT_NEAR(all.low, 0.7225, 1e-4);
  EXPECT_DOUBLE_EQ(all.high, 1);
  const Interval empty = wilsonInterval(0.5, 0);
  EXPECT_EQ(empty.low, 0);
  EXPECT_EQ(empty.high, 1);
}

TEST(CompareStats, MannWhitneyExactWithoutTies) {
  // every x below every y: U = 0, P(U <= 0) = 1 / C(6, 3) = 1/20, two-sided 0.1
  const MannWhitney a = mannWhitney({1.0, 2.0, 3.0}, {4.0, 5.0, 6.0});
  EXPECT_EQ(a.method, "exact");
  EXPECT_DOUBLE_EQ(*a.u, 0);
  EXPECT_NEAR(*a.p, 0.1, 1e-12);
  // n1 = n2 = 5, U = 2 (6 > 5, 6.5 > 5): arrangements with U <= 2 are 1 + 1 + 2 of
  // C(10, 5) = 252, two-sided 8/252; U = 2 is the 5 % critical value of the tables
  const MannWhitney b = mannWhitney({1.0, 2.0, 3.0, 6.0, 6.5}, {5.0, 7.0, 8.0, 9.0, 10.0});
  EXPECT_DOUBLE_EQ(*b.u, 2);
  EXPECT_NEAR(*b.p, 8.0 / 252, 1e-12);
  // symmetric: U of y is n1 n2 - U of x, the same p
  const MannWhitney c = mannWhitney({5.0, 7.0, 8.0, 9.0, 10.0}, {1.0, 2.0, 3.0, 6.0, 6.5});
  EXPECT_DOUBLE_EQ(*c.u, 23);
  EXPECT_NEAR(*c.p, *b.p, 1e-12);
}

TEST(CompareStats, MannWhitneyNormalWithTiesAndNever) {
  // x = 1, 2, 2, never; y = 2, 3, never, never. Ranks: 1 -> 1; the three 2s -> 3;
  // 3 -> 5; the three nevers -> 7. R1 = 1 + 3 + 3 + 7 = 14, U = 14 - 10 = 4.
  // var = 16/12 * (9 - (24 + 24) / 56) = 10.857; z = (|4 - 8| - 0.5) / 3.2950 = 1.0622
  const MannWhitney m = mannWhitney({1.0, 2.0, 2.0, never}, {2.0, 3.0, never, never});
  EXPECT_EQ(m.method, "normal");
  EXPECT_DOUBLE_EQ(*m.u, 4);
  EXPECT_NEAR(*m.p, std::erfc(1.0622097 / std::sqrt(2.0)), 1e-6);
  EXPECT_NEAR(*m.p, 0.28814, 1e-5);
}

TEST(CompareStats, MannWhitneyMatchesRsExample) {
  // R: wilcox.test(x, y) on the depression data of ?wilcox.test: W = 58, p-value = 0.1329
  // (ties within y, so the normal approximation with continuity correction)
  const Times x = {1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30};
  const Times y = {0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29};
  const MannWhitney m = mannWhitney(x, y);
  EXPECT_DOUBLE_EQ(*m.u, 58);
  EXPECT_NEAR(*m.p, 0.1329, 5e-5);
}

TEST(CompareStats, MannWhitneyDegenerateSamples) {
  const MannWhitney tied = mannWhitney({never, never}, {never, never, never});
  EXPECT_DOUBLE_EQ(*tied.u, 3);  // half of the 6 pairs
  EXPECT_DOUBLE_EQ(*tied.p, 1);
  const MannWhitney empty = mannWhitney({}, {1.0});
  EXPECT_FALSE(empty.u.has_value());
  EXPECT_FALSE(empty.p.has_value());
}

TEST(CompareStats, BootstrapMedianIsDeterministicAndBracketsTheMedian) {
  const Times t = {100.0, 120.0, 130.0, 150.0, 160.0, 170.0, 200.0, 240.0, never, never};
  const MedianInterval a = bootstrapMedian(t), b = bootstrapMedian(t);
  ASSERT_TRUE(a.median && a.low);
  EXPECT_DOUBLE_EQ(*a.median, 165.0);
  EXPECT_EQ(a.low, b.low);
  EXPECT_EQ(a.high, b.high);
  EXPECT_LE(*a.low, *a.median);
  EXPECT_GE(*a.low, 100.0);
  // 2 of 10 never: a resample's median is "never" only with 6 or more of them (P = 0.6 %,
  // under the 2.5 % of the upper end)
  ASSERT_TRUE(a.high.has_value());
  EXPECT_GE(*a.high, *a.median);
  EXPECT_LE(*a.high, 240.0);
  // 4 of 10 never: P(6 or more in a resample) = 16.6 %, so the upper end is "never"
  const MedianInterval c = bootstrapMedian({100.0, 120.0, 130.0, 150.0, 160.0, 170.0, never, never, never, never});
  EXPECT_TRUE(c.low.has_value());
  EXPECT_FALSE(c.high.has_value());
}

TEST(CompareStats, BootstrapMedianOfConstantAndOfNever) {
  const MedianInterval c = bootstrapMedian({50.0, 50.0, 50.0});
  EXPECT_DOUBLE_EQ(*c.low, 50.0);
  EXPECT_DOUBLE_EQ(*c.high, 50.0);
  const MedianInterval n = bootstrapMedian({never, never});
  EXPECT_FALSE(n.median || n.low || n.high);
  const MedianInterval e = bootstrapMedian({});
  EXPECT_FALSE(e.median.has_value());
}

// Conover's table: for n = 100 the median's 95 % interval is the 40th to the 61st order
// statistic; shuffled input, and "never" at the top
TEST(CompareStats, OrderStatisticMedianTakesTheRanksOfTheBinomial) {
  Times t;
  for (int i = 100; i >= 1; --i) t.push_back(static_cast<double>((i * 37) % 100 + 1));  // 1..100, shuffled
  const MedianInterval m = orderStatisticMedian(t);
  ASSERT_TRUE(m.median && m.low && m.high);
  EXPECT_DOUBLE_EQ(*m.median, 50.5);
  EXPECT_DOUBLE_EQ(*m.low, 40.0);
  EXPECT_DOUBLE_EQ(*m.high, 61.0);
  for (int i = 0; i < 45; ++i) t[static_cast<std::size_t>(i)] = never;  // 45 of 100 never: the 61st is among them
  const MedianInterval n = orderStatisticMedian(t);
  EXPECT_TRUE(n.low.has_value());
  EXPECT_FALSE(n.high.has_value());
  EXPECT_FALSE(orderStatisticMedian({}).median.has_value());
  const MedianInterval one = orderStatisticMedian({7.0});
  EXPECT_DOUBLE_EQ(*one.low, 7.0);
  EXPECT_DOUBLE_EQ(*one.high, 7.0);
}

// Beyond kBootstrapMaxTrials the results take the order statistics, and there the two
// agree: 6,000 completion times (a fifth never) give ends within 0.5 % of each other
TEST(CompareStats, MedianIntervalBootstrapsSmallSamplesAndAgreesWithTheOrderStatisticsOnLargeOnes) {
  Times small = {100.0, 120.0, 130.0, 150.0};
  const MedianInterval s = medianInterval(small), b = bootstrapMedian(small);
  EXPECT_EQ(s.low, b.low);
  EXPECT_EQ(s.high, b.high);
  Times large;
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> time(6.0, 0.5);
  for (std::size_t i = 0; i < kBootstrapMaxTrials + 1000; ++i) large.push_back(i % 5 == 0 ? never : std::optional<double>(time(rng)));
  const MedianInterval o = medianInterval(large), boot = bootstrapMedian(large);
  EXPECT_EQ(o.low, orderStatisticMedian(large).low);
  ASSERT_TRUE(o.low && o.high && boot.low && boot.high);
  EXPECT_NEAR(*o.low, *boot.low, 0.005 * *boot.low);
  EXPECT_NEAR(*o.high, *boot.high, 0.005 * *boot.high);
  EXPECT_LT(*o.low, *o.median);
  EXPECT_GT(*o.high, *o.median);
}

TEST(HolmAdjust, MultipliesInOrderKeepsTheOrderAndCapsAtOne) {
  const std::optional<double> none;
  const auto q = holmAdjust({0.01, 0.04, none, 0.03, 0.005});
  ASSERT_EQ(q.size(), 5u);
  // four tests: 0.005 x 4, 0.01 x 3, 0.03 x 2, 0.04 x 1 raised to the one before
  EXPECT_DOUBLE_EQ(*q[4], 0.02);
  EXPECT_DOUBLE_EQ(*q[0], 0.03);
  EXPECT_DOUBLE_EQ(*q[3], 0.06);
  EXPECT_DOUBLE_EQ(*q[1], 0.06);
  EXPECT_FALSE(q[2]);
  const auto capped = holmAdjust({0.6, 0.7});
  EXPECT_DOUBLE_EQ(*capped[0], 1.0);
  EXPECT_DOUBLE_EQ(*capped[1], 1.0);
  EXPECT_DOUBLE_EQ(*holmAdjust({0.2})[0], 0.2);  // one test: as it is
}

}  // namespace
}  // namespace herdlab::jobs
