#include "herdlab/jobs/running/simulate.h"

#include <gtest/gtest.h>

#include <set>

#include "herdlab/jobs/spec/controllers.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

TEST(Simulate, ThreadCountDoesNotChangeResults) {
  const SimulateRequest r = parseSimulateRequest(json{{"duration", 20}, {"trials", 5}, {"seed", 3}});
  EXPECT_EQ(simulate(r, 1).summary.dump(), simulate(r, 2).summary.dump());
}

TEST(Simulate, ValidationListsEveryProblemWithPointers) {
  try {
    parseSimulateRequest(json{{"shepherds", 0}, {"controller", {1, 2}}, {"world", {{"motor_noise", -1}}}, {"x", 1}});
    FAIL() << "expected a ValidationError";
  } catch (const ValidationError& e) {
    std::set<std::string> pointers;
    for (const auto& p : e.problems()) pointers.insert(p.pointer);
    EXPECT_TRUE(pointers.count("/shepherds"));
    EXPECT_TRUE(pointers.count("/controller"));
    EXPECT_TRUE(pointers.count("/world/motor_noise"));
    EXPECT_TRUE(pointers.count("/x"));
  }
}

TEST(Simulate, ControllersByNameArrayOrLookup) {
  Problems ps;
  EXPECT_EQ(resolveController(json("P"), "/c", ps)->values[0], 0.997);
  EXPECT_EQ(resolveController(json::array({0, 0, 0, 0, 0, 0, 0, 1}), "/c", ps)->values[7], 1.0);
  auto lookup = [](const std::string& n) -> std::optional<Controller> {
    if (n == "mine") return Controller{0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    return std::nullopt;
  };
  EXPECT_EQ(resolveController(json("mine"), "/c", ps, lookup)->values[2], 0.5);
  EXPECT_TRUE(ps.empty());
  EXPECT_FALSE(resolveController(json("other"), "/c", ps, lookup).has_value());
  EXPECT_FALSE(resolveController(json::array({0, 0, 0, 0, 0, 0, 0, 3}), "/c", ps).has_value());
  ASSERT_EQ(ps.size(), 2u);
  EXPECT_EQ(ps[1].pointer, "/c/7");
}

TEST(Simulate, NoiseZeroEqualsNoNoise) {
  const json base = {{"duration", 10}, {"trials", 2}, {"seed", 9}};
  json zero = base;
  zero["world"] = {{"sensor_noise", {{"goal_fp", 0}, {"element_fn", 0}}}};
  EXPECT_EQ(simulate(parseSimulateRequest(base), 1).summary["trials"],
            simulate(parseSimulateRequest(zero), 1).summary["trials"]);
}

}  // namespace
}  // namespace herdlab::jobs
