// docs/model.md §2 sensors on hand-placed scenes: a shepherd at the origin looking along +x.
#include "herdlab/simcore/sensors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/world.h"

namespace herdlab {
namespace {

constexpr double kR = 3.7;
Disk shepherd(double x, double y) { return {x, y, kR, BodyKind::kShepherd}; }
Disk element(double x, double y, BodyKind k = BodyKind::kPassive) { return {x, y, kR, k}; }
Disk goal(double x, double y) { return {x, y, 12.5, BodyKind::kGoal}; }

Reading look(const std::vector<Disk>& scene, double half_angle_deg = 2.5) {
  // body 0 is the sensing shepherd at the origin, heading +x
  return SensorGeometry(half_angle_deg).sense(0, 0, 1, 0, scene, 0);
}

TEST(Sensors, GoalStraightAheadReadsTwo) {
  EXPECT_EQ(look({shepherd(0, 0), goal(100, 0)}).value(), 2);
}

TEST(Sensors, ElementBetweenShepherdAndGoalReadsThree) {
  EXPECT_EQ(look({shepherd(0, 0), element(50, 0), goal(100, 0)}).value(), 3);
  EXPECT_EQ(look({shepherd(0, 0), element(50, 0, BodyKind::kActive), goal(100, 0)}).value(), 3);
}

TEST(Sensors, ShepherdInFrontHidesElement) {
  const Reading r = look({shepherd(0, 0), shepherd(30, 0), element(60, 0)});
  EXPECT_FALSE(r.element);
  EXPECT_EQ(r.value(), 0);
}

TEST(Sensors, GoalInFrontHidesElementButIsSeen) {
  EXPECT_EQ(look({shepherd(0, 0), goal(50, 0), element(100, 0)}).value(), 2);
}

TEST(Sensors, ElementBehindIsNotSeen) {
  EXPECT_EQ(look({shepherd(0, 0), element(-30, 0)}).value(), 0);
  EXPECT_EQ(look({shepherd(0, 0), element(-30, 0)}, 0.0).value(), 0);
}

TEST(Sensors, ElementThreeDegreesOffSeenOnlyWithWidth) {
  const double a = 3.0 * M_PI / 180.0;
  const std::vector<Disk> scene = {shepherd(0, 0), element(100 * std::cos(a), 100 * std::sin(a))};
  EXPECT_EQ(look(scene, 2.5).value(), 1);  // 3 - 2.5 deg = 0.5 deg < asin(3.7/100) = 2.1 deg
  EXPECT_EQ(look(scene, 0.0).value(), 0);  // the ideal ray passes 5.2 cm from its centre
  // mirrored to the right side as well
  const std::vector<Disk> right = {shepherd(0, 0), element(100 * std::cos(a), -100 * std::sin(a))};
  EXPECT_EQ(look(right, 2.5).value(), 1);
  EXPECT_EQ(look(right, 0.0).value(), 0);
}

TEST(Sensors, ConeEdgeMatchesAngularRadius) {
  // at distance d a disk of radius r is seen up to half_angle + asin(r/d) off the heading
  const double d = 200, edge = 2.5 + std::asin(kR / d) * 180 / M_PI;
  auto at = [&](double deg) {
    const double a = deg * M_PI / 180;
    return look({shepherd(0, 0), element(d * std::cos(a), d * std::sin(a))}).element;
  };
  EXPECT_TRUE(at(edge - 0.01));
  EXPECT_FALSE(at(edge + 0.01));
}

TEST(Sensors, NearestSeenBodyDecidesWithWidthDistance) {
  // a shepherd slightly off-axis but nearer (centre distance - radius) hides the element
  const Reading r = look({shepherd(0, 0), shepherd(40, 1.0), element(45, 0)});
  EXPECT_FALSE(r.element);
  const Reading r2 = look({shepherd(0, 0), shepherd(60, 1.0), element(45, 0)});
  EXPECT_TRUE(r2.element);
}

TEST(Sensors, IdealRayUsesEntryDistance) {
  // element centre on the ray at 50 (enters at 46.3); a shepherd 3.5 cm off the ray at
  // 48 enters at 48 - sqrt(3.7^2 - 3.5^2) = 46.8: the element is nearer
  EXPECT_TRUE(look({shepherd(0, 0), shepherd(48, 3.5), element(50, 0)}, 0.0).element);
}

TEST(Sensors, WorldReadsTheSameScene) {
  WorldConfig cfg;
  cfg.goal.x_cm = 100;
  World w(cfg, 1, 0, 1, 7);
  w.setPose(0, {0, 0, 0});
  w.setPose(1, {50, 0, 0});
  EXPECT_EQ(w.trueReading(0).value(), 3);
  w.setPose(0, {0, 0, M_PI});  // turned around: nothing
  EXPECT_EQ(w.trueReading(0).value(), 0);
}

// noise: each probability over 10,000 control steps of a fixed scene (docs/model.md §2)
double fractionOnes(double goal_fp, double goal_fn, double el_fp, double el_fn, bool goal_seen, bool el_seen,
                    bool goal_bit) {
  WorldConfig cfg;
  cfg.sensor_noise = {goal_fp, goal_fn, el_fp, el_fn};
  cfg.goal.x_cm = goal_seen ? 100 : -100;
  World w(cfg, 1, 0, 1, 42);
  w.setPose(0, {0, 0, 0});
  w.setPose(1, el_seen ? Pose{40, 0, 0} : Pose{0, 300, 0});  // ahead, or off to the side
  Controller still{};
  int ones = 0;
  for (int i = 0; i < 10000; ++i) {
    w.controlTick(still);
    const Reading r = w.readings()[0];
    ones += goal_bit ? r.goal : r.element;
  }
  return ones / 10000.0;
}

TEST(SensorNoise, GoalFalsePositive) { EXPECT_NEAR(fractionOnes(0.3, 0, 0, 0, false, false, true), 0.3, 0.02); }
TEST(SensorNoise, GoalFalseNegative) { EXPECT_NEAR(1 - fractionOnes(0, 0.3, 0, 0, true, false, true), 0.3, 0.02); }
TEST(SensorNoise, ElementFalsePositive) { EXPECT_NEAR(fractionOnes(0, 0, 0.3, 0, false, false, false), 0.3, 0.02); }
TEST(SensorNoise, ElementFalseNegative) { EXPECT_NEAR(1 - fractionOnes(0, 0, 0, 0.3, false, true, false), 0.3, 0.02); }
TEST(SensorNoise, NoNoiseNoFlips) {
  EXPECT_EQ(fractionOnes(0, 0, 0, 0, false, false, true), 0.0);
  EXPECT_EQ(fractionOnes(0, 0, 0, 0, true, true, false), 1.0);
}

TEST(SensorNoise, BitsFlipIndependently) {
  // goal fp only: the element bit of an empty scene never flips
  EXPECT_EQ(fractionOnes(0.5, 0, 0, 0, false, false, false), 0.0);
}

}  // namespace
}  // namespace herdlab
