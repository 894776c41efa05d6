#include "herdlab/simcore/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace herdlab {
namespace {

TEST(Rng, SplitMix64MatchesReferenceValues) {
  // the first outputs of the reference splitmix64 generator seeded with 0
  std::uint64_t state = 0;
  auto next = [&] {
    const std::uint64_t out = splitmix64(state);
    state += 0x9E3779B97F4A7C15ULL;
    return out;
  };
  EXPECT_EQ(next(), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(next(), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(next(), 0x06C45D188009454FULL);
}

TEST(Rng, StreamsAndTrialsAreDistinct) {
  std::set<std::uint64_t> seen;
  for (std::uint64_t cell = 0; cell < 10; ++cell)
    for (std::uint64_t t = 0; t < 100; ++t) seen.insert(trialSeed(1, cell, t));
  EXPECT_EQ(seen.size(), 1000u);
  EXPECT_NE(trialSeed(1, 0, 1), trialSeed(1, 1, 0));  // order matters
  Rng a = Rng::forStream(5, Stream::kMotorNoise), b = Rng::forStream(5, Stream::kSensorNoise);
  EXPECT_NE(a.next(), b.next());
}

TEST(Rng, UniformAndNormalMoments) {
  Rng r(2024);
  double su = 0, sn = 0, sn2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = r.normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
}

TEST(Rng, StateRoundTrip) {
  Rng r(7);
  r.normal();  // leaves a cached spare
  const Rng::State st = r.state();
  const double a = r.normal(), b = r.uniform();
  Rng s(0);
  s.setState(st);
  EXPECT_EQ(s.normal(), a);
  EXPECT_EQ(s.uniform(), b);
}

}  // namespace
}  // namespace herdlab
