// The free flight of World: a body that cannot touch anything within the next step moves
// outside Box2D, and only the pairs that can touch within a control period are looked at.
// With Box2D's contacts (contacts = box2d) it must never miss a contact, and must move a
// body exactly as Box2D would (to float rounding), so that the simulated model is the one
// with every body in Box2D (solver.free_flight = false); with Enki's (the default), the
// pairs it looks at must hold every contact, so that a trial is the same bit for bit as
// one that looks at every pair.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"
#include "herdlab/simcore/world.h"

namespace herdlab {
namespace {

struct Outcome {
  long missed = 0;
  double engaged_share = 0;
};

Outcome simulate(const WorldConfig& cfg, int m, int na, int np, std::uint64_t seed, double seconds,
             const Controller& controller) {
  World w(cfg, m, na, np, seed);
  EXPECT_TRUE(w.placeRandomly());
  const long ticks = std::lround(seconds / cfg.control_dt_s);
  for (long k = 0; k < ticks; ++k) {
    w.controlTick(controller);
    for (int s = 0; s < cfg.stepsPerControl(); ++s) w.physicsStep();
  }
  return {w.missedContacts(), double(w.engagedBodySteps()) / double(w.bodySteps())};
}

// setups that stress the bounds: fast elements, gliding elements without friction,
// crowds, a small initialisation region, bouncy contacts
struct StressCase {
  const char* what;
  WorldConfig world;
  int m, na, np;
  double seconds;
};
std::vector<StressCase> stressCases(ContactSolver contacts) {
  WorldConfig plain;
  WorldConfig fast;
  fast.active.speed = 2.0;
  WorldConfig glide;
  glide.passive.mu = 0;
  glide.passive.viscous_per_s = 0;
  WorldConfig tight;
  tight.init_region.side_cm = 100;
  WorldConfig bouncy;
  bouncy.restitution.mobile = 1.0;
  bouncy.restitution.goal = 1.0;
  std::vector<StressCase> cases = {{"default 5 + 5", plain, 3, 5, 5, 300},
                                   {"fast actives", fast, 3, 10, 0, 300},
                                   {"gliding passives", glide, 3, 0, 10, 300},
                                   {"crowded", plain, 25, 50, 50, 30},
                                   {"tight start", tight, 5, 5, 5, 120},
                                   {"bouncy", bouncy, 3, 5, 5, 300}};
  for (StressCase& c : cases) c.world.contacts = contacts;
  return cases;
}

TEST(FreeFlight, NeverMissesAContact) {
  const Controller ap = *findPreset("A+P");
  for (const StressCase& c : stressCases(ContactSolver::kBox2d))
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const Outcome r = simulate(c.world, c.m, c.na, c.np, trialSeed(42, 0, seed), c.seconds, ap);
      EXPECT_EQ(r.missed, 0) << c.what << ", seed " << seed;
      EXPECT_LT(r.engaged_share, 1.0) << c.what;  // free flight did happen
    }
}

// Free flight moves bodies as Box2D would: the same scene with every body in Box2D stays
// within float rounding of it until the first contacts make the two diverge (chaos)
TEST(FreeFlight, MovesBodiesAsBox2dWould) {
  WorldConfig free_cfg;
  free_cfg.contacts = ContactSolver::kBox2d;
  free_cfg.goal.x_cm = 5000;  // nothing to touch
  WorldConfig box2d_cfg = free_cfg;
  box2d_cfg.solver.free_flight = false;
  // shepherds driving and turning, a sliding passive element, far from one another
  World a(free_cfg, 2, 0, 1, 7), b(box2d_cfg, 2, 0, 1, 7);
  for (World* w : {&a, &b}) {
    w->setPose(0, {0, 0, 0.2});
    w->setPose(1, {300, 0, 2.0});
    w->setPose(2, {-300, 50, 0});
    w->setVelocity(2, 10, -3);
  }
  const Controller c{0.9, 0.4, 0.9, 0.4, 0.9, 0.4, 0.9, 0.4};
  for (int k = 0; k < 100; ++k) {
    a.controlTick(c);
    b.controlTick(c);
    for (int s = 0; s < 10; ++s) {
      a.physicsStep();
      b.physicsStep();
    }
    for (int i = 0; i < 3; ++i) {
      ASSERT_NEAR(a.pose(i).x, b.pose(i).x, 1e-3) << "body " << i << " at tick " << k;
      ASSERT_NEAR(a.pose(i).y, b.pose(i).y, 1e-3) << "body " << i << " at tick " << k;
      ASSERT_NEAR(a.pose(i).heading, b.pose(i).heading, 1e-9);
    }
  }
  EXPECT_EQ(a.engagedBodySteps(), 0);
  EXPECT_EQ(b.engagedBodySteps(), b.bodySteps());
  EXPECT_GT(a.pose(2).x, -300.0);  // the passive element slid
}

// Every pose of every control step of a scene, hashed (FNV-1a over the doubles' bits).
std::uint64_t trajectoryHash(const WorldConfig& cfg, int m, int na, int np, std::uint64_t seed, double seconds,
                             const Controller& c) {
  World w(cfg, m, na, np, seed);
  EXPECT_TRUE(w.placeRandomly());
  std::uint64_t h = 0xcbf29ce484222325ULL;
  auto mix = [&](double x) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    for (int i = 0; i < 8; ++i) {
      h ^= (bits >> (8 * i)) & 0xff;
      h *= 0x100000001b3ULL;
    }
  };
  const long ticks = std::lround(seconds / cfg.control_dt_s);
  for (long k = 0; k < ticks; ++k) {
    w.controlTick(c);
    for (int s = 0; s < cfg.stepsPerControl(); ++s) w.physicsStep();
    for (int i = 0; i < w.bodyCount(); ++i) {
      mix(w.pose(i).x);
      mix(w.pose(i).y);
      mix(w.pose(i).heading);
    }
  }
  return h;
}

// With Enki's contacts, the pairs looked at (those that can touch within a control period)
// hold every contact: the same scenes looking at every pair are the same bit for bit.
TEST(FreeFlight, EnkisContactsSeeEveryPairThatTouches) {
  const Controller ap = *findPreset("A+P");
  for (const StressCase& c : stressCases(ContactSolver::kEnki)) {
    WorldConfig all = c.world;
    all.solver.free_flight = false;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const std::uint64_t s = trialSeed(42, 0, seed);
      EXPECT_EQ(trajectoryHash(c.world, c.m, c.na, c.np, s, c.seconds, ap),
                trajectoryHash(all, c.m, c.na, c.np, s, c.seconds, ap))
          << c.what << ", seed " << seed;
    }
  }
}

// One fixed scene, pinned: 3 shepherds, 2 active and 2 passive elements for 60 s, every
// pose of every control step hashed, with each contact solver. A change of what is
// simulated, or of the Box2D version, changes the hash: if that is intended, say so in
// the commit and store the new value.
TEST(FixedScene, TrajectoryHashIsPinned) {
  WorldConfig cfg;
  const Controller ap = *findPreset("A+P");
  const std::uint64_t enki = trajectoryHash(cfg, 3, 2, 2, trialSeed(2026, 0, 0), 60, ap);
  EXPECT_EQ(enki, 0x6f1742035ef9d416ULL) << std::hex << "contacts enki: hash 0x" << enki;
  // Box2D's contacts: the same hash as the builds before contacts became a world field
  cfg.contacts = ContactSolver::kBox2d;
  const std::uint64_t h = trajectoryHash(cfg, 3, 2, 2, trialSeed(2026, 0, 0), 60, ap);
  EXPECT_EQ(h, 0xde4a5d70ad867152ULL) << std::hex << "contacts box2d: hash 0x" << h;
}

}  // namespace
}  // namespace herdlab
