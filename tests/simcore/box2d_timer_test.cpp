// Box2D's profiling timers are no-ops in herdlab (simcore/src/box2d_timer.cpp): if the
// interposition ever stops working, b2Profile fills with real times again and the
// simulation loses half its speed. This catches that.
#include <box2d/box2d.h>
#include <gtest/gtest.h>

#include "herdlab/simcore/world.h"

TEST(Box2dTimer, ProfilingTimersAreDisabled) {
  b2Timer t;
  volatile double spin = 0;
  for (int i = 0; i < 100000; ++i) spin = spin + i;  // a real timer reads > 0 after this
  EXPECT_EQ(t.GetMilliseconds(), 0.0f);
  // and inside libbox2d itself: a step's profile stays zero
  b2World world(b2Vec2(0, 0));
  b2BodyDef def;
  def.type = b2_dynamicBody;
  b2CircleShape c;
  c.m_radius = 1;
  world.CreateBody(&def)->CreateFixture(&c, 1.0f);
  for (int i = 0; i < 100; ++i) world.Step(0.01f, 8, 3);
  EXPECT_EQ(world.GetProfile().step, 0.0f);
  EXPECT_EQ(world.GetProfile().solve, 0.0f);
}
