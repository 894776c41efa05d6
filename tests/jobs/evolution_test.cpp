#include "herdlab/jobs/evolution/evolution.h"

#include <gtest/gtest.h>

#include "herdlab/jobs/evolution/cmaes_json.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/running/simulate.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

EvolutionConfig tiny() {
  EvolutionConfig c;
  c.generations = 3;
  c.population = 6;
  c.trials = 2;
  c.duration_s = 20;
  c.runs = 2;
  c.post_evaluations = 4;
  c.seed = 5;
  return c;
}

json studyJson(const EvolutionStudy& s, int threads, std::vector<json>* generations = nullptr) {
  EvolutionSpec spec{s.config(), "combined", ""};
  const EvolutionResult r = s.run(threads, [&](const GenerationReport& g) {
    if (generations)
      generations->push_back({g.run, g.generation, g.best, g.median, g.mean, g.sigma, g.best_so_far,
                              cmaesStateToJson(*g.state)});
  });
  return evolutionResultToJson(spec, r);
}

TEST(Evolution, OneAndTwoThreadsGiveTheSameStudy) {
  const EvolutionStudy s(tiny());
  std::vector<json> g1, g2;
  const json a = studyJson(s, 1, &g1), b = studyJson(s, 2, &g2);
  EXPECT_EQ(a.dump(), b.dump());
  EXPECT_EQ(json(g1).dump(), json(g2).dump());
  EXPECT_EQ(g1.size(), 6u);  // 2 runs x 3 generations
}

TEST(Evolution, ControllersStayInRangeAndReportsAreConsistent) {
  EvolutionConfig c = tiny();
  c.sigma0 = 5;  // wide: genotypes far outside [-1, 1]
  const EvolutionStudy s(c);
  int reports = 0;
  const EvolutionResult r = s.run(2, [&](const GenerationReport& g) {
    ++reports;
    EXPECT_TRUE(controllerInRange(g.best_so_far));
    EXPECT_LE(g.best, g.median);
    EXPECT_LE(g.best_so_far_fitness, g.best);
    EXPECT_EQ(g.generation, g.state->generation);
  });
  EXPECT_EQ(reports, 6);
  for (const RunOutcome& o : r.runs) {
    EXPECT_TRUE(controllerInRange(o.best));
    EXPECT_EQ(o.post.trials, 4);
    EXPECT_EQ(o.stop, StopReason::kMaxGenerations);
  }
  EXPECT_EQ(r.final_controller, r.runs[r.best_run].best);
  EXPECT_LE(r.runs[r.best_run].post.stats.mean_fitness, r.runs[1 - r.best_run].post.stats.mean_fitness);
}

TEST(Evolution, ResumingFromAGenerationsStateGivesTheSameRun) {
  EvolutionConfig c = tiny();
  c.generations = 5;
  const EvolutionStudy s(c);
  std::vector<json> uninterrupted;
  std::optional<json> saved;  // the state after generation 2, as it would be stored
  const RunOutcome full = s.evolveRun(1, 2, [&](const GenerationReport& g) {
    uninterrupted.push_back({g.best, g.mean, g.sigma, g.best_so_far});
    if (g.generation == 2) saved = cmaesStateToJson(*g.state);
  });
  ASSERT_TRUE(saved);
  const CmaesState restored = cmaesStateFromJson(json::parse(saved->dump()));
  std::vector<json> resumed;
  const RunOutcome again = s.evolveRun(1, 1, [&](const GenerationReport& g) {
    resumed.push_back({g.best, g.mean, g.sigma, g.best_so_far});
  }, restored);
  ASSERT_EQ(resumed.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(resumed[i].dump(), uninterrupted[2 + i].dump());
  EXPECT_EQ(runOutcomeToJson(full).dump(), runOutcomeToJson(again).dump());
}

TEST(Evolution, CmaesStateJsonRoundTripIsExact) {
  Cmaes es(Eigen::VectorXd::Zero(8), 0.72, 20, 3);
  for (int g = 0; g < 4; ++g) {
    std::vector<double> f;
    for (const auto& x : es.ask()) f.push_back(x.squaredNorm() + 1.0 / 3.0);
    es.tell(f);
  }
  const json j = cmaesStateToJson(es.state());
  const CmaesState back = cmaesStateFromJson(json::parse(j.dump()));
  EXPECT_EQ(cmaesStateToJson(back).dump(), j.dump());
  EXPECT_TRUE((back.C.array() == es.state().C.array()).all());
  EXPECT_THROW(cmaesStateFromJson(json{{"mean", {1, 2}}}), std::invalid_argument);
}

TEST(Evolution, ParamsValidationNamesEveryField) {
  try {
    parseEvolutionParams(json{{"scenario", "mixed"}, {"generations", 0}, {"population", 1}, {"sigma0", -1},
                              {"bogus", true}},
                         nullptr, 1);
    FAIL();
  } catch (const ValidationError& e) {
    std::set<std::string> p;
    for (const auto& x : e.problems()) p.insert(x.pointer);
    EXPECT_TRUE(p.count("/params/scenario"));
    EXPECT_TRUE(p.count("/params/generations"));
    EXPECT_TRUE(p.count("/params/population"));
    EXPECT_TRUE(p.count("/params/bogus"));
  }
  EXPECT_THROW(parseEvolutionParams(json{{"scenario", "active"}, {"active", 3}}, nullptr, 1), ValidationError);
  const EvolutionSpec s = parseEvolutionParams(json{{"scenario", "passive"}}, nullptr, 1);
  EXPECT_EQ(s.config.active, 0);
  EXPECT_EQ(s.config.passive, 10);
  EXPECT_EQ(s.config.generations, 500);
  EXPECT_EQ(s.config.runs, 30);
  int a = 0, p = 0;
  ASSERT_TRUE(applyScenario("combined", 11, a, p));
  EXPECT_EQ(a, 6);
  EXPECT_EQ(p, 5);
}

// A small study learns something: its best beats its first generation's mean clearly,
// and its final controller herds better than standing still. With the default world a
// trial's F varies with its random start by a coefficient of variation near 0.9, and a
// study this small only selects lucky starts; so the bodies start clustered in an 80 cm
// square 150 cm from the goal (CV near 0.3), where 3 trials per candidate carry signal.
TEST(Evolution, SmallStudyImprovesAndBeatsStandingStill) {
  EvolutionConfig c;
  c.world.init_region.side_cm = 80;
  c.world.init_region.center_cm = {150, 0};
  c.generations = 15;
  c.population = 10;
  c.trials = 3;
  c.duration_s = 120;
  c.runs = 1;
  c.post_evaluations = 10;
  c.seed = 1;
  const EvolutionStudy s(c);
  double first_mean = 0, last_best_so_far = 0;
  const EvolutionResult r = s.run(2, [&](const GenerationReport& g) {
    if (g.generation == 1) first_mean = g.mean;
    last_best_so_far = g.best_so_far_fitness;
  });
  EXPECT_LT(last_best_so_far, 0.5 * first_mean);

  // herdlab simulate's path: the evolved controller against all zeros, same seeds
  auto meanF = [&](const Controller& ctrl) {
    SimulateRequest req;
    req.world = c.world;
    req.controller = ControllerRef{"", ctrl};
    req.duration_s = 120;
    req.trials = 30;
    req.seed = 77;
    return simulate(req, 2).summary["mean_fitness"].get<double>();
  };
  EXPECT_LT(meanF(r.final_controller), meanF(Controller{}));
}

}  // namespace
}  // namespace herdlab::jobs
