#include "herdlab/simcore/config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/trial.h"

namespace herdlab {
namespace {

bool names(const FieldErrors& e, const std::string& field) {
  return std::any_of(e.begin(), e.end(), [&](const FieldError& x) { return x.field == field; });
}

TEST(Config, DefaultsAreSpecsAndValid) {
  const WorldConfig w;
  EXPECT_TRUE(w.validate().empty());
  EXPECT_EQ(w.stepsPerControl(), 10);
  EXPECT_EQ(w.body.radius_cm, 3.7);
  EXPECT_EQ(w.max_wheel_speed_cm_s, 12.8);
  EXPECT_EQ(w.active.speed, 0.5);
  EXPECT_EQ(w.init_region.side_cm, 300);
}

TEST(Config, EveryBadFieldIsNamed) {
  WorldConfig w;
  w.motor_noise = -0.1;
  w.sensor_noise.element_fn = 1.5;
  w.active.speed = NAN;
  w.control_dt_s = 0.105;  // not a multiple of 0.01
  w.init_region.side_cm = 0;
  const FieldErrors e = w.validate();
  EXPECT_TRUE(names(e, "motor_noise"));
  EXPECT_TRUE(names(e, "sensor_noise.element_fn"));
  EXPECT_TRUE(names(e, "active.speed"));
  EXPECT_TRUE(names(e, "control_dt"));
  EXPECT_TRUE(names(e, "init_region.side"));
  EXPECT_EQ(e.size(), 5u);
}

// Box2D holds positions as floats: a goal at 1e100 cm became infinite there and aborted the
// process (b2Body's position.IsValid assertion), so positions are bounded, to 1 km
TEST(Config, PositionsStayWhereBox2dCanHoldThem) {
  WorldConfig w;
  w.goal.x_cm = 1e100;
  w.goal.y_cm = -1e6;
  w.init_region.center_cm = {1e300, 2e5};
  const FieldErrors e = w.validate();
  EXPECT_TRUE(names(e, "goal.x"));
  EXPECT_TRUE(names(e, "goal.y"));
  EXPECT_TRUE(names(e, "init_region.center.x"));
  EXPECT_TRUE(names(e, "init_region.center.y"));
  EXPECT_EQ(e.size(), 4u);
  EXPECT_NE(e[0].problem.find("got 1e+100"), std::string::npos) << e[0].problem;
  w.goal.x_cm = -100000.5;  // said as it is, not rounded to -100000
  EXPECT_NE(w.validate()[0].problem.find("got -100000.5"), std::string::npos) << w.validate()[0].problem;
  // the flight terms stay finite in every product (c1 = c2 = 1e308 made positions infinite)
  WorldConfig flight;
  flight.active.c1 = 1e308;
  flight.active.k_sh = -1;
  flight.active.d_el_cm = 1e6;
  const FieldErrors f = flight.validate();
  EXPECT_TRUE(names(f, "active.c1"));
  EXPECT_TRUE(names(f, "active.k_sh"));
  EXPECT_TRUE(names(f, "active.d_el"));
  w.goal = {};
  w.goal.x_cm = -1e5;
  w.init_region.center_cm = {1e5, -1e5};
  EXPECT_TRUE(w.validate().empty());
}

TEST(Config, TrialSetupChecksCountsDurationAndPacking) {
  const WorldConfig w;
  TrialSetup s;
  s.controller = *findPreset("A");
  EXPECT_TRUE(s.validate(w).empty());
  s.active = 0;
  s.passive = 0;
  EXPECT_TRUE(names(s.validate(w), "active"));
  s = TrialSetup{};
  s.duration_s = 10.05;
  EXPECT_TRUE(names(s.validate(w), "duration"));
  s.duration_s = 1e-300;  // a whole number of control steps, but none
  EXPECT_TRUE(names(s.validate(w), "duration"));
  s.duration_s = w.control_dt_s;  // one is enough
  EXPECT_FALSE(names(s.validate(w), "duration"));
  s = TrialSetup{};
  s.shepherds = 1000;
  s.active = 1000;  // 2005 discs of 43 cm^2 in 9 m^2
  EXPECT_TRUE(names(s.validate(w), "shepherds"));
  s = TrialSetup{};
  s.controller[3] = 1.2;
  EXPECT_TRUE(names(s.validate(w), "controller"));
}

TEST(Controllers, PresetsAndGenotype) {
  ASSERT_EQ(presetControllers().size(), 3u);
  EXPECT_EQ((*findPreset("A+P"))[6], 0.794);
  EXPECT_EQ((*findPreset("P"))[5], -1.0);
  EXPECT_FALSE(findPreset("B").has_value());
  const Controller v = controllerFromGenotype({0, 1, -1, 50, -50, 1000, -1000, 0.5});
  EXPECT_EQ(v[0], 0.0);
  EXPECT_NEAR(v[1], (1 - std::exp(-1.0)) / (1 + std::exp(-1.0)), 1e-15);
  EXPECT_NEAR(v[2], -v[1], 1e-15);
  EXPECT_TRUE(controllerInRange(v));
  EXPECT_EQ(v[5], 1.0);
  EXPECT_EQ(v[6], -1.0);
}

}  // namespace
}  // namespace herdlab
