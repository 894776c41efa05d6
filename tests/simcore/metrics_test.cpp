// docs/model.md §4 outcomes on scripted positions, against values worked out by hand.
#include "herdlab/simcore/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace herdlab {
namespace {

TEST(Fitness, HandComputedTerm) {
  // two elements at (100, 0) and (100, 20), r = 3.7, goal at the origin:
  // centroid (100, 10); scatter 10^2 + 10^2 = 200; dispersion 200 / (4*2*3.7^2) = 1.82615...
  // |centroid - g|^2 = 10100; f = 18444.12...
  const std::vector<Vec2d> e = {{100, 0}, {100, 20}};
  const SecondSample s = fitnessTerm(e, {0, 0}, 3.7);
  EXPECT_NEAR(s.dispersion, 200.0 / (4 * 2 * 3.7 * 3.7), 1e-12);
  EXPECT_NEAR(s.centroid_distance_cm, std::sqrt(10100.0), 1e-9);
  EXPECT_NEAR(s.f, 200.0 / (4 * 2 * 3.7 * 3.7) * 10100.0, 1e-6);
  EXPECT_NEAR(s.f, 18444.12, 0.01);
}

TEST(Fitness, ZeroWhenGatheredOnTheGoalOrAtOnePoint) {
  EXPECT_EQ(fitnessTerm(std::vector<Vec2d>{{10, 0}, {-10, 0}}, {0, 0}, 3.7).f, 0.0);   // centroid on goal
  EXPECT_EQ(fitnessTerm(std::vector<Vec2d>{{90, 40}, {90, 40}}, {0, 0}, 3.7).f, 0.0);  // no scatter
}

TEST(Fitness, WeightedByTimeOverEachSecond) {
  WorldConfig cfg;  // control_dt 0.1, region radius 50
  MetricsRecorder rec(cfg, 3.0);
  const std::vector<Vec2d> e = {{100, 0}, {100, 20}};
  for (int k = 0; k <= 30; ++k) rec.observe(k * 0.1, e);
  const TrialMetrics m = std::move(rec).finish(e);
  const double f = 200.0 / (4 * 2 * 3.7 * 3.7) * 10100.0;
  EXPECT_NEAR(m.fitness, (1 + 2 + 3) * f, 1e-6);  // F = sum_t t f(t)
  ASSERT_EQ(m.series.size(), 3u);
  EXPECT_EQ(m.series[2].t_s, 3);
  EXPECT_EQ(m.success, 0.0);
  EXPECT_FALSE(m.completion_time.has_value());
}

TEST(Outcomes, CompletionIsFirstControlStepWithAllInside) {
  WorldConfig cfg;
  MetricsRecorder rec(cfg, 4.0);
  const std::vector<Vec2d> out = {{10, 0}, {60, 0}};    // one of two inside
  const std::vector<Vec2d> in = {{10, 0}, {0, -49.9}};  // both inside
  for (int k = 0; k <= 40; ++k) {
    const double t = k * 0.1;
    // all inside from t = 1.5 to 2.0, then one leaves again
    rec.observe(t, (k >= 15 && k <= 20) ? in : out);
  }
  const TrialMetrics m = std::move(rec).finish(out);
  ASSERT_TRUE(m.completion_time.has_value());
  EXPECT_NEAR(*m.completion_time, 1.5, 1e-12);
  EXPECT_EQ(m.success, 0.5);  // at the end one of two is inside
  EXPECT_EQ(m.series[1].fraction_inside, 1.0);  // t = 2
  EXPECT_EQ(m.series[0].fraction_inside, 0.5);  // t = 1
}

TEST(Outcomes, FractionInsideCountsCentres) {
  const std::vector<Vec2d> e = {{0, 50}, {50.01, 0}, {-30, -30}, {100, 100}};
  EXPECT_DOUBLE_EQ(fractionInside(e, {0, 0}, 50), 0.5);
  EXPECT_DOUBLE_EQ(fractionInside(e, {100, 100}, 1), 0.25);
}

}  // namespace
}  // namespace herdlab
