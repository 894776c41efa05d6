#include "herdlab/simcore/trial.h"

#include <gtest/gtest.h>

#include "herdlab/simcore/rng.h"

namespace herdlab {
namespace {

TrialSetup small(std::uint64_t seed) {
  TrialSetup s;
  s.controller = *findPreset("A+P");
  s.duration_s = 30;
  s.seed = seed;
  return s;
}

TEST(Trial, SameSeedIdenticalOutcomesAndTrajectory) {
  const WorldConfig w;
  TrialSetup s = small(trialSeed(1, 0, 0));
  s.trajectory_every = 5;
  const TrialResult a = runTrial(w, s), b = runTrial(w, s);
  EXPECT_EQ(a.metrics.fitness, b.metrics.fitness);
  EXPECT_EQ(a.metrics.success, b.metrics.success);
  ASSERT_TRUE(a.trajectory && b.trajectory);
  ASSERT_EQ(a.trajectory->frames.size(), 30u * 10 / 5 + 1);
  for (std::size_t i = 0; i < a.trajectory->frames.size(); ++i)
    ASSERT_EQ(a.trajectory->frames[i].poses, b.trajectory->frames[i].poses);
  EXPECT_EQ(a.trajectory->frames.back().t_s, 30.0);
}

TEST(Trial, DifferentSeedsDifferentStarts) {
  const WorldConfig w;
  TrialSetup s1 = small(1), s2 = small(2);
  s1.trajectory_every = s2.trajectory_every = 1;
  s1.duration_s = s2.duration_s = 1;
  const TrialResult a = runTrial(w, s1), b = runTrial(w, s2);
  EXPECT_NE(a.trajectory->frames[0].poses, b.trajectory->frames[0].poses);
}

TEST(Trial, SeriesHasOneSamplePerSecondAndFitnessIsItsWeightedSum) {
  const WorldConfig w;
  const TrialResult r = runTrial(w, small(5));
  ASSERT_EQ(r.metrics.series.size(), 30u);
  double F = 0;
  for (const SecondSample& s : r.metrics.series) F += s.t_s * s.f;
  EXPECT_DOUBLE_EQ(F, r.metrics.fitness);
  EXPECT_DOUBLE_EQ(r.metrics.series.back().fraction_inside, r.metrics.success);
  EXPECT_TRUE(r.warning.empty());
}

TEST(Trial, StopPredicateCancels) {
  const WorldConfig w;
  int asked = 0;
  const TrialResult r = runTrial(w, small(5), [&] { return ++asked >= 3; });
  EXPECT_TRUE(r.cancelled);
  EXPECT_EQ(asked, 3);
}

TEST(Trial, InvalidSetupThrows) {
  const WorldConfig w;
  TrialSetup s = small(1);
  s.shepherds = 0;
  EXPECT_THROW(runTrial(w, s), std::invalid_argument);
}

}  // namespace
}  // namespace herdlab
