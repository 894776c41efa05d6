#include "herdlab/jobs/stats/stats.h"

#include <gtest/gtest.h>

namespace herdlab::jobs {
namespace {

TEST(Stats, MeanAndSampleStd) {
  const CellStats s = cellStats({0.0, 0.5, 1.0}, {std::nullopt, 10.0, 20.0}, {1, 2, 3});
  EXPECT_DOUBLE_EQ(s.mean_success, 0.5);
  EXPECT_DOUBLE_EQ(s.std_success, 0.5);  // sqrt((0.25 + 0 + 0.25) / 2)
  EXPECT_EQ(s.completed, 2);
  EXPECT_DOUBLE_EQ(s.mean_fitness, 2.0);
  EXPECT_DOUBLE_EQ(*s.completion_median, 20.0);  // sorted: 10, 20, never
}

TEST(Stats, MedianIsNullWhenFewerThanHalfCompleted) {
  EXPECT_FALSE(quantileWithNever({1.0, std::nullopt, std::nullopt}, 0.5).has_value());
  EXPECT_FALSE(quantileWithNever({std::nullopt}, 0.5).has_value());
  // exactly half: the last finite value
  EXPECT_DOUBLE_EQ(*quantileWithNever({4.0, std::nullopt, 2.0, std::nullopt}, 0.5), 4.0);
  EXPECT_DOUBLE_EQ(*quantileWithNever({4.0, 2.0, 8.0, 6.0}, 0.5), 5.0);
  EXPECT_DOUBLE_EQ(*quantileWithNever({4.0, 2.0, 8.0, 6.0, 10.0}, 0.25), 4.0);
}

TEST(Stats, OneTrialHasZeroStd) {
  const CellStats s = cellStats({0.7}, {std::nullopt}, {5});
  EXPECT_EQ(s.std_success, 0.0);
  EXPECT_FALSE(s.completion_median.has_value());
}

}  // namespace
}  // namespace herdlab::jobs
