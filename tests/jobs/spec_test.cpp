#include "herdlab/jobs/spec/spec.h"

#include "herdlab/jobs/estimate/calibration.h"
#include "herdlab/jobs/estimate/correction.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "herdlab/jobs/estimate/reference.h"
#include "herdlab/jobs/spec/json_reader.h"

#include <gtest/gtest.h>

#include <set>

namespace herdlab::jobs {
namespace {

using nlohmann::json;

std::set<std::string> pointers(const json& spec) {
  try {
    parseSpec(spec);
  } catch (const ValidationError& e) {
    std::set<std::string> p;
    for (const auto& x : e.problems()) p.insert(x.pointer);
    return p;
  }
  return {};
}

TEST(Spec, PublishedDefaultsForEveryKind) {
  const ExperimentSpec g = parseSpec(json{{"kind", "generalization"}});
  EXPECT_EQ(g.cells.size(), 3u * 3 * 5 * 10);  // controllers x scenarios x m x n
  EXPECT_EQ(g.trials, 100);
  EXPECT_EQ(g.duration_s, 1500);
  EXPECT_EQ(g.totalTrials(), 45000);
  const Cell& last = g.cells.back();
  EXPECT_EQ(last.controller.name, "A+P");
  EXPECT_EQ(last.scenario, "combined");
  EXPECT_EQ(last.shepherds, 25);
  EXPECT_EQ(last.active, 50);
  EXPECT_EQ(last.passive, 50);

  const ExperimentSpec r = parseSpec(json{{"kind", "ratio"}});
  EXPECT_EQ(r.cells.size(), 3u * 11);
  EXPECT_EQ(r.cells[3].active, 3);
  EXPECT_EQ(r.cells[3].passive, 7);

  const ExperimentSpec s = parseSpec(json{{"kind", "speed"}});
  EXPECT_EQ(s.cells.size(), 3u * 6);
  EXPECT_EQ(s.cells[5].world.active.speed, 2.0);
  EXPECT_EQ(s.cells[5].vars["active_speed"], 2.0);
  EXPECT_EQ(s.cells[5].active, 10);
  EXPECT_EQ(s.cells[5].passive, 0);

  const ExperimentSpec n = parseSpec(json{{"kind", "noise"}});
  EXPECT_EQ(n.cells.size(), 3u * 3 * 4 * 11);
  const Cell& c = n.cells[11 + 3];  // second condition (goal fp, element fn), p = 0.3
  EXPECT_EQ(c.vars["noise_goal"], "fp");
  EXPECT_EQ(c.vars["noise_element"], "fn");
  EXPECT_DOUBLE_EQ(c.world.sensor_noise.goal_fp, 0.3);
  EXPECT_DOUBLE_EQ(c.world.sensor_noise.element_fn, 0.3);
  EXPECT_EQ(c.world.sensor_noise.element_fp, 0.0);

  const ExperimentSpec e = parseSpec(json{{"kind", "evaluation"}});
  ASSERT_EQ(e.cells.size(), 1u);
  EXPECT_EQ(e.cells[0].controller.name, "A+P");

  const ExperimentSpec w = parseSpec(json{{"kind", "sweep"}});
  EXPECT_EQ(w.cells.size(), 3u * 1 * 3 * 4);
  EXPECT_EQ(w.var_columns, (std::vector<std::string>{"init_region.side", "sensor_half_angle"}));
  EXPECT_EQ(w.cells[0].world.init_region.side_cm, 100);
  EXPECT_EQ(w.cells[3].world.sensor_half_angle_deg, 5);

  const ExperimentSpec v = parseSpec(json{{"kind", "evolution"}});
  ASSERT_TRUE(v.evolution);
  EXPECT_EQ(v.evolution->config.generations, 500);
  EXPECT_EQ(v.evolution->config.runs, 30);
  EXPECT_EQ(v.totalTrials(), 30L * (500 * 20 * 20 + 100));
}

// a sweep over fields with named values (docs/model.md §7 generalised: the readings presets)
TEST(Spec, SweepOverNamedValues) {
  const ExperimentSpec w = parseSpec(json{
      {"kind", "sweep"},
      {"params", {{"controllers", {"A"}}, {"scenarios", {"active"}},
                  {"parameters", {{"active.order", {"walk-motor-clamp", "walk-clamp"}}, {"init_region.shape", {"square", "disk"}}}}}}});
  ASSERT_EQ(w.cells.size(), 4u);
  EXPECT_EQ(w.var_columns, (std::vector<std::string>{"active.order", "init_region.shape"}));
  EXPECT_EQ(w.cells[1].vars["init_region.shape"], "disk");
  EXPECT_EQ(w.cells[1].world.init_region.shape, RegionShape::kDisk);
  EXPECT_EQ(w.cells[2].world.active.order, WalkOrder::kWalkClamp);
  EXPECT_EQ(w.cells[2].world.init_region.shape, RegionShape::kSquare);
  EXPECT_EQ(parseSpec(w.resolved).resolved, w.resolved);
  const auto bad = pointers(json{{"kind", "sweep"},
                                 {"params", {{"parameters", {{"active.order", {"walk-clamp", 3, "spin"}}, {"init_region.shape", {1}}}}}}});
  EXPECT_EQ(bad, (std::set<std::string>{"/params/parameters/active.order/1", "/params/parameters/active.order/2",
                                        "/params/parameters/init_region.shape/0"}));
}

TEST(Spec, ResolvedSpecParsesBackToItself) {
  for (const std::string& kind : kindNames()) {
    const ExperimentSpec a = parseSpec(json{{"kind", kind}, {"seed", 9}, {"world", {{"motor_noise", 0.1}}}});
    const ExperimentSpec b = parseSpec(a.resolved);
    EXPECT_EQ(a.resolved, b.resolved) << kind;
    EXPECT_EQ(specHash(a.resolved), specHash(b.resolved));
    EXPECT_EQ(a.resolved["world"]["motor_noise"], 0.1);
  }
  EXPECT_NE(specHash(parseSpec(json{{"kind", "ratio"}, {"seed", 1}}).resolved),
            specHash(parseSpec(json{{"kind", "ratio"}, {"seed", 2}}).resolved));
}

TEST(Spec, EveryProblemAtItsPointer) {
  const auto p = pointers(json{{"kind", "generalization"},
                               {"bogus", 1},
                               {"world", {{"sensor_half_angle", -1}, {"nope", 2}}},
                               {"params", {{"shepherds", {5, 10, -3}}, {"controllers", {"A", "Z"}}, {"extra", true}, {"trials", 0}}}});
  EXPECT_TRUE(p.count("/bogus"));
  EXPECT_TRUE(p.count("/world/sensor_half_angle"));
  EXPECT_TRUE(p.count("/world/nope"));
  EXPECT_TRUE(p.count("/params/shepherds/2"));
  EXPECT_TRUE(p.count("/params/controllers/1"));
  EXPECT_TRUE(p.count("/params/extra"));
  EXPECT_TRUE(p.count("/params/trials"));
  EXPECT_TRUE(pointers(json{{"kind", "dance"}}).count("/kind"));
  EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"a/b~c", 1}}).count("/a~1b~0c"));  // an unknown key, escaped (RFC 6901)
  EXPECT_TRUE(pointers(json{{"name", "x"}}).count("/kind"));
  EXPECT_TRUE(pointers(json::array()).count(""));
  EXPECT_TRUE(pointers(json{{"kind", "ratio"}, {"params", {{"active_counts", {3, 12}}}}}).count("/params/active_counts/1"));
  EXPECT_TRUE(pointers(json{{"kind", "noise"}, {"params", {{"conditions", {{{"goal", "fq"}}}}}}}).count("/params/conditions/0/goal"));
  EXPECT_TRUE(pointers(json{{"kind", "sweep"}, {"params", {{"parameters", {{"wings", {1}}}}}}}).count("/params/parameters/wings"));
  EXPECT_TRUE(pointers(json{{"kind", "sweep"}, {"params", {{"parameters", {{"motor_noise", {0.1, 2}}}}}}}).count("/params/parameters/motor_noise"));
  EXPECT_TRUE(pointers(json{{"kind", "evolution"}, {"params", {{"population", 1}}}}).count("/params/population"));
  EXPECT_TRUE(pointers(json{{"kind", "speed"}, {"params", {{"active_speeds", {0.5, -1}}}}}).count("/params/active_speeds/1"));
  // a name is one line of text; an evolved controller's name is one GET /controllers/{name} reaches
  EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"name", std::string("a\nb")}}).count("/name"));
  EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"name", std::string("a\0b", 3)}}).count("/name"));
  EXPECT_FALSE(pointers(json{{"kind", "evaluation"}, {"name", "Ratio, 10 × 20 — rerun"}}).count("/name"));
  std::string e200;
  for (int i = 0; i < 200; ++i) e200 += "é";  // 200 characters, 400 bytes
  EXPECT_FALSE(pointers(json{{"kind", "evaluation"}, {"name", e200}}).count("/name"));
  EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"name", e200 + "é"}}).count("/name"));
  for (const char* bad : {"   ", "a\u0085b", "report\u202Efdp.csv", "a\u2028b", "\u200F"})
    EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"name", bad}}).count("/name")) << bad;
  for (const char* bad : {"..", ".", "a/b", "", "x y"})
    EXPECT_TRUE(pointers(json{{"kind", "evolution"}, {"params", {{"controller_name", bad}}}}).count("/params/controller_name")) << bad;
  EXPECT_FALSE(pointers(json{{"kind", "evolution"}, {"params", {{"controller_name", "mine-2.1"}}}}).count("/params/controller_name"));
}

// nlohmann keeps the last of a key given twice: {"kind": "evaluation", "kind": "sweep"} ran
// a sweep. A document with one is refused at the key's pointer, arrays counted.
TEST(Spec, AKeyGivenTwiceIsNamedWhereItIs) {
  auto twice = [](const std::string& text) -> std::string {
    try {
      const nlohmann::json j = parseJsonDocument(text);
      return j.is_discarded() ? "not JSON" : "";
    } catch (const ValidationError& e) {
      return e.problems().at(0).pointer;
    }
  };
  EXPECT_EQ(twice(R"({"kind": "evaluation", "kind": "sweep"})"), "/kind");
  EXPECT_EQ(twice(R"({"params": {"a": [1, [2], {"x": 1}, {"y": 1, "y": 2}]}})"), "/params/a/3/y");
  EXPECT_EQ(twice(R"({"a/b~": 1, "a/b~": 2})"), "/a~1b~0");
  EXPECT_EQ(twice(R"([{"x": 1}, {"x": 1}])"), "");  // one key in each of two objects
  EXPECT_EQ(twice(R"({"a": {"x": 1}, "b": {"x": 1}})"), "");
  EXPECT_EQ(twice(R"({"kind": )"), "not JSON");
  // nesting is bounded: 200,000 levels once overflowed the stack of an error message's dump()
  EXPECT_EQ(twice(std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']')), "");
  EXPECT_EQ(twice("{\"a\": " + std::string(200000, '[') + std::string(200000, ']') + "}"), "/a" + [] {
    std::string p;
    for (std::size_t i = 1; i < kMaxJsonDepth; ++i) p += "/0";
    return p;
  }());
  EXPECT_EQ(parseJsonDocument(R"({"a": [1, {"b": null}], "c": "d"})"), nlohmann::json::parse(R"({"a": [1, {"b": null}], "c": "d"})"));
}

TEST(Spec, ImpossibleCombinationsAreRejected) {
  // 25 + 100 bodies do not fit into a 100 cm square
  const auto p = pointers(json{{"kind", "generalization"}, {"world", {{"init_region", {{"side", 100}}}}},
                               {"params", {{"shepherds", {5}}, {"elements", {10, 100}}}}});
  EXPECT_TRUE(p.count("/params/elements/1"));
  EXPECT_FALSE(p.count("/params/elements/0"));
  EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"params", {{"duration", 10.05}}}}).count("/params/duration"));
  EXPECT_TRUE(pointers(json{{"kind", "evaluation"}, {"params", {{"active", 0}, {"passive", 0}}}}).count("/params/active"));
}

TEST(Spec, ExpansionIsBoundedBeforeItHappens) {
  json ms = json::array(), ns = json::array();
  for (int i = 1; i <= 400; ++i) {
    ms.push_back(i);
    ns.push_back(i);
  }
  EXPECT_TRUE(pointers(json{{"kind", "generalization"}, {"params", {{"shepherds", ms}, {"elements", ns}}}}).count("/params"));
  json grid = json::object();
  for (const char* p : {"motor_noise", "sensor_half_angle", "active.speed", "passive.mu", "active.k_sh", "active.k_el"})
    grid[p] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8};  // 8^6 = 262,144 combinations
  EXPECT_TRUE(pointers(json{{"kind", "sweep"}, {"params", {{"parameters", grid}}}}).count("/params"));
}

TEST(Spec, ControllersByNameStoredOrInline) {
  auto lookup = [](const std::string& n) -> std::optional<Controller> {
    if (n == "mine") return Controller{0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8};
    return std::nullopt;
  };
  const ExperimentSpec s = parseSpec(
      json{{"kind", "speed"}, {"params", {{"controllers", {"mine", {0, 0, 0, 0, 0, 0, 0, 1}}}, {"active_speeds", {1}}}}}, lookup);
  ASSERT_EQ(s.cells.size(), 2u);
  EXPECT_EQ(s.cells[0].controller.values[7], 0.8);
  EXPECT_TRUE(s.cells[1].controller.name.empty());
  // resolved controllers carry their values: they parse without the lookup
  EXPECT_EQ(parseSpec(s.resolved).cells[0].controller.values[7], 0.8);
}

TEST(Spec, EstimateCountsTrialsAndTime) {
  const ExperimentSpec s = parseSpec(json{{"kind", "ratio"}, {"params", {{"trials", 10}, {"duration", 100}}}});
  const CostModel model = costModelHere();
  const Estimate e = estimate(s, 2, model);
  EXPECT_EQ(e.trials, 330);
  EXPECT_DOUBLE_EQ(e.simulated_s, 33000);
  EXPECT_GT(e.wall_s, 0);
  EXPECT_LT(e.wall_s, e.simulated_s);  // faster than real time by far
  EXPECT_LT(estimate(s, 2, model).wall_s, estimate(s, 1, model).wall_s);
}

}  // namespace
}  // namespace herdlab::jobs
