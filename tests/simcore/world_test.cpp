// docs/model.md §2–3 dynamics: differential drive, active elements' flight, passive friction.
#include "herdlab/simcore/world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace herdlab {
namespace {

Controller uniform(double vl, double vr) { return {vl, vr, vl, vr, vl, vr, vl, vr}; }

// Runs `seconds` of control ticks and physics steps.
void run(World& w, const Controller& c, double seconds) {
  const int ticks = static_cast<int>(std::lround(seconds / w.config().control_dt_s));
  for (int k = 0; k < ticks; ++k) {
    w.controlTick(c);
    for (int s = 0; s < w.config().stepsPerControl(); ++s) w.physicsStep();
  }
}

WorldConfig quietWorld() {
  WorldConfig cfg;
  cfg.motor_noise = 0;
  cfg.goal.x_cm = 5000;  // out of the way
  return cfg;
}

double dist(Pose a, Pose b) { return std::hypot(a.x - b.x, a.y - b.y); }

TEST(Drive, StraightCovers128cmIn10s) {
  const WorldConfig cfg = quietWorld();
  World w(cfg, 1, 0, 0, 1);
  w.setPose(0, {0, 0, 0.3});
  run(w, uniform(1, 1), 10);
  const Pose p = w.pose(0);
  EXPECT_NEAR(std::hypot(p.x, p.y), 128.0, 1.28);
  EXPECT_NEAR(p.heading, 0.3, 1e-5);
}

TEST(Drive, SpinTurnsAtTwiceSpeedOverWheelBase) {
  const WorldConfig cfg = quietWorld();
  World w(cfg, 1, 0, 0, 1);
  w.setPose(0, {0, 0, 0});
  run(w, uniform(1, -1), 1);
  const double expected = 2 * 12.8 / 5.1;  // rad/s, clockwise: left wheel forward
  EXPECT_NEAR(-w.pose(0).heading, expected, 0.01 * expected);
  EXPECT_NEAR(std::hypot(w.pose(0).x, w.pose(0).y), 0.0, 1e-3);  // spins in place
}

TEST(Drive, MotorNoiseKeepsWheelsWithinBounds) {
  WorldConfig cfg = quietWorld();
  cfg.motor_noise = 0.05;
  World w(cfg, 1, 0, 0, 3);
  w.setPose(0, {0, 0, 0});
  bool varied = false;
  for (int k = 0; k < 200; ++k) {
    w.controlTick(uniform(0.5, 1.0));
    const WheelSpeeds s = w.wheels(0);
    EXPECT_GE(s.left_cm_s, 0.5 * 12.8 * 0.95 - 1e-9);
    EXPECT_LE(s.left_cm_s, 0.5 * 12.8 * 1.05 + 1e-9);
    EXPECT_LE(s.right_cm_s, 12.8);  // clamped to [-s, s]
    varied |= std::abs(s.left_cm_s - 6.4) > 1e-3;
  }
  EXPECT_TRUE(varied);
}

// an active element alone with a stationary shepherd 15 cm away flees: by the flight rule
// alone (random walk off, motor noise on), and on average over seeds with the default
// random walk of 12.8 cm/s, which then moves it more than the force does
class ActiveFlees : public ::testing::TestWithParam<int> {};

// the distance between shepherd and element after `seconds`, and the largest wheel speed
std::pair<double, double> fleeFrom(const WorldConfig& cfg, int side, std::uint64_t seed, double seconds) {
  World w(cfg, 1, 1, 0, seed);
  const Pose offsets[4] = {{0, 15, 0}, {0, -15, 0}, {15, 0, 0}, {-15, 0, 0}};  // left, right, front, back
  w.setPose(1, {0, 0, 0});
  w.setPose(0, offsets[side]);
  const Controller still{};
  double fastest = 0;
  for (int k = 0; k < std::lround(seconds * 10); ++k) {
    w.controlTick(still);
    fastest = std::max({fastest, std::abs(w.wheels(1).left_cm_s), std::abs(w.wheels(1).right_cm_s)});
    for (int s = 0; s < 10; ++s) w.physicsStep();
  }
  return {dist(w.pose(0), w.pose(1)), fastest};
}

TEST_P(ActiveFlees, ByTheFlightRuleEndsFartherThan20cm) {
  WorldConfig cfg;
  cfg.goal.x_cm = 5000;
  cfg.active.wheel_noise_std_cm_s = 0;
  const auto [d, fastest] = fleeFrom(cfg, GetParam(), 11 + GetParam(), 5);
  EXPECT_GT(d, 20.0);
  EXPECT_LE(fastest, cfg.active.speed * cfg.max_wheel_speed_cm_s + 1e-12);
}

TEST_P(ActiveFlees, WithTheRandomWalkEndsFartherOnAverageAndRespectsSpeedLimit) {
  WorldConfig cfg;  // default: random walk of 12.8 cm/s and motor noise on
  cfg.goal.x_cm = 5000;
  WorldConfig alone = cfg;  // the same walk with the shepherd too far away to matter
  alone.active.d_sh_cm = 0;
  double with = 0, without = 0;
  constexpr int kSeeds = 200;
  for (int seed = 0; seed < kSeeds; ++seed) {
    const auto [d, fastest] = fleeFrom(cfg, GetParam(), 100 + seed, 5);
    EXPECT_LE(fastest, cfg.active.speed * cfg.max_wheel_speed_cm_s + 1e-12);
    with += d / kSeeds;
    without += fleeFrom(alone, GetParam(), 100 + seed, 5).first / kSeeds;
  }
  // the same random numbers, with and without the shepherd's push
  EXPECT_GT(with, without + 2.0) << "with " << with << " without " << without;
}
INSTANTIATE_TEST_SUITE_P(LeftRightFrontBack, ActiveFlees, ::testing::Values(0, 1, 2, 3));

// The four orders of random walk, motor noise and clamp (docs/model.md §3; docs: readings) draw the
// same random numbers and differ only in how they combine them.
std::vector<WheelSpeeds> activeWheels(const WorldConfig& cfg, int ticks) {
  World w(cfg, 1, 1, 0, 21);
  w.setPose(0, {0, -15, 0});
  w.setPose(1, {0, 0, 0});
  std::vector<WheelSpeeds> out;
  for (int k = 0; k < ticks; ++k) {
    w.controlTick(Controller{});  // the shepherd stands still whatever its motor noise
    out.push_back(w.wheels(1));
    for (int s = 0; s < 10; ++s) w.physicsStep();
  }
  return out;
}

TEST(Active, WalkOrdersDifferOnlyInHowTheyCombine) {
  WorldConfig cfg;
  cfg.goal.x_cm = 5000;
  const double limit = cfg.active.speed * cfg.max_wheel_speed_cm_s;
  auto with = [&](WalkOrder order, double motor_noise) {
    WorldConfig c = cfg;
    c.active.order = order;
    c.motor_noise = motor_noise;
    return activeWheels(c, 300);
  };
  // without motor noise, every order is clamp(force + walk)
  const auto plain = with(WalkOrder::kWalkMotorClamp, 0);
  for (WalkOrder o : {WalkOrder::kMotorWalkClamp, WalkOrder::kWalkClampMotor, WalkOrder::kWalkClamp}) {
    const auto other = with(o, 0);
    for (std::size_t k = 0; k < plain.size(); ++k) {
      EXPECT_EQ(other[k].left_cm_s, plain[k].left_cm_s);
      EXPECT_EQ(other[k].right_cm_s, plain[k].right_cm_s);
    }
  }
  // walk-clamp leaves the motor noise out: the same wheels as with motor noise 0
  const auto no_motor = with(WalkOrder::kWalkClamp, 0.05);
  for (std::size_t k = 0; k < plain.size(); ++k) EXPECT_EQ(no_motor[k].left_cm_s, plain[k].left_cm_s);
  // the default and motor-walk-clamp stay within the limit; walk-clamp-motor, whose
  // factor comes after the clamp, goes over it by up to the motor noise
  double over = 0;
  for (WalkOrder o : {WalkOrder::kWalkMotorClamp, WalkOrder::kMotorWalkClamp, WalkOrder::kWalkClampMotor}) {
    bool differs = false;
    const auto ws = with(o, 0.05);
    for (std::size_t k = 0; k < ws.size(); ++k) {
      const double m = std::max(std::abs(ws[k].left_cm_s), std::abs(ws[k].right_cm_s));
      if (o == WalkOrder::kWalkClampMotor) {
        over = std::max(over, m - limit);
        EXPECT_LE(m, limit * 1.05 + 1e-12);
      } else {
        EXPECT_LE(m, limit + 1e-12);
      }
      differs |= ws[k].left_cm_s != plain[k].left_cm_s;
    }
    EXPECT_TRUE(differs);
  }
  EXPECT_GT(over, 0.0);
}

TEST(Active, TurnsTowardsTheForce) {
  // a shepherd on the element's right pushes it left: the left turn shows as wr > wl
  WorldConfig cfg = quietWorld();
  cfg.active.wheel_noise_std_cm_s = 0;
  World w(cfg, 1, 1, 0, 5);
  w.setPose(1, {0, 0, 0});
  w.setPose(0, {0, -15, 0});
  w.controlTick(Controller{});
  const double f = 500.0 / (15 * 15);  // k_sh / d^2, along +y (the element's left)
  EXPECT_NEAR(w.wheels(1).left_cm_s, -1.3 * f, 1e-9);
  EXPECT_NEAR(w.wheels(1).right_cm_s, 1.3 * f, 1e-9);
}

TEST(Active, ZeroSpeedNeverMoves) {
  WorldConfig cfg;
  cfg.active.speed = 0;
  cfg.goal.x_cm = 5000;
  World w(cfg, 1, 2, 0, 9);
  w.setPose(0, {0, 100, 0});
  w.setPose(1, {0, 0, 0});
  w.setPose(2, {8, 0, 1});
  run(w, Controller{}, 5);
  EXPECT_EQ(w.pose(1).x, 0.0);
  EXPECT_EQ(w.pose(2).x, 8.0);
}

// Enki's collision (docs/model.md §10): bodies move with the speed they had, then two that
// overlap get the collision impulse on their speeds (restitution e = 0.81) and are moved
// apart by their mass ratio, half the overlap each. A robot driving straight at v into a
// resting passive element therefore pushes it, once the pair is in step, at v - f / (1 + e),
// where f = mu g dt is the speed the ground takes from the element in one step: the
// element's speed after the kick, less f, must still close on the robot by exactly
// f / (1 + e) per step (the overlap the deinterlace halves). Where f exceeds what a kick
// can give ((1 + e) v), the element stops every step and moves only by the deinterlace:
// v / 2. This is the same recursion written out in one dimension.
double enkiPushSpeed(double v, double mu, double dt, double e, double seconds) {
  double robot = 0, element = 7.4, u = 0;  // centres 7.4 cm apart: touching
  const double f = mu * kEnkiGravity * dt;
  double x1 = 0;
  const int steps = static_cast<int>(std::lround(seconds / dt));
  for (int k = 0; k < steps; ++k) {
    u = std::max(0.0, u - f);  // Enki's dry friction stops the element rather than reversing it
    u /= 1.0 + 0.01 * dt;      // and the viscous damping
    robot += v * dt;
    element += u * dt;
    const double overlap = 7.4 - (element - robot);
    if (overlap > 0) {
      u += 0.5 * (1.0 + e) * (v - u);  // equal masses: the element gets half of (1 + e) (v - u)
      robot -= 0.5 * overlap;
      element += 0.5 * overlap;
    }
    if (k == steps / 5) x1 = element;
  }
  return (element - x1) / (seconds - (steps / 5 + 1) * dt);
}

// docs/model.md §2-3: a robot is never slowed by friction, and whatever the element's
// friction it moves the element it drives into as Enki does: 12.66 of 12.8 cm/s at mu 2.5,
// 11.45 at mu 25, 7.38 at mu 100 (the recursion above). Before herdlab took Enki's
// collision, the element's friction acted inside Box2D's contact solve and stalled the
// robot: 4.1 cm/s at mu 100.
TEST(Passive, PushedAtEnkisSpeedAtAnyFriction) {
  for (const ContactSolver contacts : {ContactSolver::kEnki, ContactSolver::kBox2d})
  for (const double mu : {0.0, 2.5, 10.0, 25.0, 50.0, 100.0}) {
    WorldConfig cfg = quietWorld();
    cfg.contacts = contacts;
    cfg.passive.mu = mu;
    World w(cfg, 1, 0, 1, 2);
    w.setPose(0, {0, 0, 0});
    w.setPose(1, {8, 0, 0});
    run(w, uniform(1, 1), 1);  // contact established
    const Pose start = w.pose(1);
    run(w, uniform(1, 1), 4);
    const double speed = (w.pose(1).x - start.x) / 4.0;
    const double enki = enkiPushSpeed(cfg.max_wheel_speed_cm_s, mu, cfg.physics_dt_s, cfg.restitution.mobile, 5.0);
    EXPECT_NEAR(speed, enki, 0.01 * enki) << "mu " << mu;
    EXPECT_GT(w.pose(1).x, w.pose(0).x);                     // still in front
    EXPECT_LT(dist(w.pose(0), w.pose(1)), 2 * 3.7 + 0.5);    // and still at the robot
    EXPECT_NEAR(w.pose(1).y, 0.0, 1e-6);                     // straight ahead
  }
  // the rule's own figures, for the reader
  EXPECT_NEAR(enkiPushSpeed(12.8, 2.5, 0.01, 0.81, 5.0), 12.8 - 0.24525 / 1.81, 0.01);
  EXPECT_NEAR(enkiPushSpeed(12.8, 100, 0.01, 0.81, 5.0), 12.8 - 9.81 / 1.81, 0.05);
  EXPECT_NEAR(enkiPushSpeed(12.8, 1000, 0.01, 0.81, 5.0), 6.4, 0.01);
}

// Enki's deinterlace: a robot creeping into a resting element (here at 0.1 cm/s, far below
// what the ground takes from the element in a step) still displaces it, at half its speed,
// as in Enki; friction never stalls a push.
TEST(Passive, ACreepingRobotDisplacesARestingElementAtHalfItsSpeed) {
  for (const ContactSolver contacts : {ContactSolver::kEnki, ContactSolver::kBox2d})
  for (const double mu : {2.5, 100.0}) {
    WorldConfig cfg = quietWorld();
    cfg.contacts = contacts;
    cfg.passive.mu = mu;
    World w(cfg, 1, 0, 1, 2);
    w.setPose(0, {0, 0, 0});
    w.setPose(1, {7.4, 0, 0});  // touching the robot
    const double v = 0.1;
    run(w, uniform(v / cfg.max_wheel_speed_cm_s, v / cfg.max_wheel_speed_cm_s), 10);
    EXPECT_NEAR(w.pose(1).x - 7.4, 0.5 * v * 10, 0.05 * 0.5 * v * 10) << "mu " << mu;
  }
}

// Enki's impulse acts on every pair that overlaps, whether the two approach or not: two
// overlapping elements that move apart at 5 cm/s each are moved apart and then turned
// towards each other, -(1 + e)(v_ab . n) / 2 each (e = 0.81): 5 - 9.05 = -4.05 cm/s.
// Box2D's contacts leave separating bodies as they are.
TEST(Contacts, EnkisImpulsePullsTogetherTwoThatOverlapAndSeparate) {
  for (const ContactSolver contacts : {ContactSolver::kEnki, ContactSolver::kBox2d}) {
    WorldConfig cfg = quietWorld();
    cfg.contacts = contacts;
    cfg.passive.mu = 0;
    cfg.passive.viscous_per_s = 0;
    World w(cfg, 0, 0, 2, 2);
    w.setPose(0, {0, 0, 0});
    w.setPose(1, {7.2, 0, 0});  // 0.2 cm of overlap
    w.setVelocity(0, -5, 0);
    w.setVelocity(1, 5, 0);
    w.physicsStep();
    EXPECT_NEAR(w.pose(1).x - w.pose(0).x, 7.4, 1e-6);  // apart, in both
    if (contacts == ContactSolver::kEnki) {
      EXPECT_NEAR(w.velocity(0).x, -5 + 0.5 * 1.81 * 10, 1e-9);
      EXPECT_NEAR(w.velocity(1).x, 5 - 0.5 * 1.81 * 10, 1e-9);
    } else {
      EXPECT_NEAR(w.velocity(0).x, -5, 1e-4);
      EXPECT_NEAR(w.velocity(1).x, 5, 1e-4);
    }
  }
}

// Enki resolves the pairs in the order the bodies were made (the goal object, shepherds,
// active, passive elements), not by where they are: a robot pushing a row of two elements
// to the right and its mirror image pushing them to the left move them the same way.
// (Taken in order along x, the push would reach the far element a step later one way.)
TEST(Contacts, PairsAreTakenInTheOrderTheBodiesWereMadeNotByPlace) {
  WorldConfig cfg = quietWorld();
  World right(cfg, 1, 0, 2, 2), left(cfg, 1, 0, 2, 2);
  right.setPose(0, {0, 0, 0});
  right.setPose(1, {7.5, 0, 0});
  right.setPose(2, {14.95, 0, 0});
  left.setPose(0, {0, 0, M_PI});
  left.setPose(1, {-7.5, 0, 0});
  left.setPose(2, {-14.95, 0, 0});
  for (int k = 0; k < 30; ++k) {
    run(right, uniform(1, 1), 0.1);
    run(left, uniform(1, 1), 0.1);
    for (int i = 0; i < 3; ++i) ASSERT_NEAR(right.pose(i).x, -left.pose(i).x, 1e-9) << "body " << i << ", tick " << k;
  }
  EXPECT_GT(right.pose(2).x, 14.95 + 5);  // the far element was pushed along
}

TEST(Passive, ReleasedAt10cmPerSecondStopsAfter041s) {
  const WorldConfig cfg = quietWorld();
  World w(cfg, 0, 0, 1, 2);
  w.setPose(0, {0, 0, 0});
  w.setVelocity(0, 10, 0);
  int steps = 0;
  while (w.velocity(0).x > 1e-9 && steps < 1000) {
    w.physicsStep();
    ++steps;
  }
  EXPECT_NEAR(steps * cfg.physics_dt_s, 0.41, 0.05);
  EXPECT_NEAR(w.pose(0).x, 2.0, 0.3);
  EXPECT_LT(std::abs(w.velocity(0).x), 1e-9);  // snaps to zero (to rounding), never reverses
  const double x = w.pose(0).x;
  for (int s = 0; s < 100; ++s) w.physicsStep();
  EXPECT_NEAR(w.pose(0).x, x, 1e-6);
}

TEST(Passive, SpinningStopsAt24_5RadPerSecondSquared) {
  const WorldConfig cfg = quietWorld();
  World w(cfg, 0, 0, 1, 2);
  w.setPose(0, {0, 0, 0});
  w.setVelocity(0, 0, 0, 4.9);
  int steps = 0;
  while (w.angularVelocity(0) > 1e-9 && steps < 1000) {
    w.physicsStep();
    ++steps;
  }
  EXPECT_NEAR(steps * cfg.physics_dt_s, 4.9 / 24.525, 0.03);
}

TEST(Passive, UntouchedNeverMoves) {
  const WorldConfig cfg = quietWorld();
  World w(cfg, 1, 0, 3, 4);
  w.setPose(0, {0, -300, 0});
  w.setPose(1, {0, 0, 0.5});
  w.setPose(2, {20, 0, 1.0});
  w.setPose(3, {-7.4, 0, 0});  // touching nothing but close to a neighbour
  run(w, uniform(0, 0), 10);
  EXPECT_EQ(w.pose(1).x, 0.0);
  EXPECT_EQ(w.pose(1).y, 0.0);
  EXPECT_EQ(w.pose(2).x, 20.0);
  EXPECT_FLOAT_EQ(static_cast<float>(w.pose(3).x), -7.4f);  // to float precision
}

TEST(Placement, NoOverlapInsideRegion) {
  WorldConfig cfg;
  World w(cfg, 25, 50, 50, 123);
  ASSERT_TRUE(w.placeRandomly());
  const double r = cfg.body.radius_cm;
  for (int i = 0; i < w.bodyCount(); ++i) {
    const Pose p = w.pose(i);
    EXPECT_LE(std::abs(p.x), 150.0);
    EXPECT_LE(std::abs(p.y), 150.0);
    EXPECT_GE(std::hypot(p.x, p.y), cfg.goal.radius_cm + r);
    for (int j = 0; j < i; ++j) EXPECT_GE(dist(p, w.pose(j)), 2 * r - 1e-4);
  }
}

TEST(Placement, DiskRegion) {
  WorldConfig cfg;
  cfg.init_region.shape = RegionShape::kDisk;
  cfg.init_region.radius_cm = 80;
  cfg.init_region.center_cm = {200, 0};
  World w(cfg, 5, 5, 5, 3);
  ASSERT_TRUE(w.placeRandomly());
  for (int i = 0; i < w.bodyCount(); ++i) EXPECT_LE(std::hypot(w.pose(i).x - 200, w.pose(i).y), 80.0);
}

TEST(Placement, SameSeedSameStartOtherSeedOtherStart) {
  WorldConfig cfg;
  World a(cfg, 3, 5, 5, 99), b(cfg, 3, 5, 5, 99), c(cfg, 3, 5, 5, 100);
  a.placeRandomly();
  b.placeRandomly();
  c.placeRandomly();
  EXPECT_EQ(a.pose(4).x, b.pose(4).x);
  EXPECT_EQ(a.pose(4).heading, b.pose(4).heading);
  EXPECT_NE(a.pose(4).x, c.pose(4).x);
}

}  // namespace
}  // namespace herdlab
