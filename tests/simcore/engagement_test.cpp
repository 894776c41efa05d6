// The free flight of World: a body that cannot touch anything within the next step moves
// outside Box2D. It must never miss a contact, and must move a body exactly as Box2D
// would (to float rounding), so that the simulated model is the one with every body in
// Box2D (solver.free_flight = false).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>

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
TEST(FreeFlight, NeverMissesAContact) {
  const Controller ap = *findPreset("A+P");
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
  struct Case {
    const char* what;
    WorldConfig world;
    int m, na, np;
    double seconds;
  } cases[] = {{"default 5 + 5", WorldConfig{}, 3, 5, 5, 300},
               {"fast actives", fast, 3, 10, 0, 300},
               {"gliding passives", glide, 3, 0, 10, 300},
               {"crowded", WorldConfig{}, 25, 50, 50, 30},
               {"tight start", tight, 5, 5, 5, 120},
               {"bouncy", bouncy, 3, 5, 5, 300}};
  for (const Case& c : cases)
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

// One fixed scene, pinned: 3 shepherds, 2 active and 2 passive elements for 60 s, every
// pose of every control step hashed (FNV-1a over the doubles' bits). A change of what is
// simulated, or of the Box2D version, changes the hash: if that is intended, say so in
// the commit and store the new value.
TEST(FixedScene, TrajectoryHashIsPinned) {
  const WorldConfig cfg;
  World w(cfg, 3, 2, 2, trialSeed(2026, 0, 0));
  ASSERT_TRUE(w.placeRandomly());
  // a small scene: the initialisation region of the default world, bodies near the goal
  const Controller c = *findPreset("A+P");
  std::uint64_t h = 0xcbf29ce484222325ULL;
  auto mix = [&](double x) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    for (int i = 0; i < 8; ++i) {
      h ^= (bits >> (8 * i)) & 0xff;
      h *= 0x100000001b3ULL;
    }
  };
  for (int k = 0; k < 600; ++k) {
    w.controlTick(c);
    for (int s = 0; s < cfg.stepsPerControl(); ++s) w.physicsStep();
    for (int i = 0; i < w.bodyCount(); ++i) {
      mix(w.pose(i).x);
      mix(w.pose(i).y);
      mix(w.pose(i).heading);
    }
  }
  EXPECT_EQ(h, 0xde4a5d70ad867152ULL) << std::hex << "hash 0x" << h;
}

}  // namespace
}  // namespace herdlab
