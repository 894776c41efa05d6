// The evolution study, run by its one engine (the pool's EvolutionJob) on a database in
// memory, as herdlab evolve runs it.
#include "herdlab/jobs/evolution/evolution.h"

#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>
#include <sstream>

#include "herdlab/jobs/evolution/cmaes_json.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/scenario.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

json tinyParams() {
  return {{"scenario", "combined"}, {"generations", 3}, {"population", 6}, {"trials", 2},
          {"duration", 20},         {"runs", 2},       {"post_evaluations", 4}};
}

json specOf(const json& params, const json& world = nullptr, int seed = 5) {
  json spec = {{"kind", "evolution"}, {"name", "test evolution"}, {"seed", seed}, {"params", params}};
  if (!world.is_null()) spec["world"] = world;
  return spec;
}

struct Study {
  json results;                          // as GET /experiments/{id}/results
  std::vector<GenerationRow> generations;  // with their states
  std::string csv;                       // generations.csv
  ExperimentRow row;
};

Study read(Storage& storage, long id) {
  Study s;
  s.row = *storage.experiment(id);
  s.results = resultsToJson(storage, s.row);
  s.generations = storage.generations(id, true);
  std::ostringstream csv;
  writeGenerationsCsv(storage, s.row, csv);
  s.csv = csv.str();
  return s;
}

Study evolve(const json& spec, int threads) {
  Storage storage(":memory:");
  PoolOptions o;
  o.workers = threads;
  Pool pool(storage, o);
  const long id = pool.submit(spec);
  EXPECT_EQ(pool.wait(id), Status::kDone) << storage.experiment(id)->error;
  return read(storage, id);
}

EvolutionConfig configOf(const json& spec) { return parseSpec(spec, {}).evolution->config; }

// Mean (fitness, success) of `c` over the setups `setup(t)`, t < n, run here directly.
std::pair<double, double> rate(const EvolutionConfig& c, int n, const std::function<TrialSetup(int)>& setup) {
  double f = 0, s = 0;
  for (int t = 0; t < n; ++t) {
    const TrialResult r = runTrial(c.world, setup(t));
    f += r.metrics.fitness;
    s += r.metrics.success;
  }
  return {f / n, s / n};
}

TEST(Evolution, OneAndTwoThreadsGiveTheSameStudy) {
  json params = tinyParams();
  params["selection"] = "reevaluate";
  params["reevaluate_top"] = 3;
  params["reevaluate_trials"] = 2;
  params["evaluate_every"] = 2;
  params["evaluate_trials"] = 2;
  const Study a = evolve(specOf(params), 1), b = evolve(specOf(params), 2);
  EXPECT_EQ(a.results.dump(), b.results.dump());
  EXPECT_EQ(a.csv, b.csv);
  EXPECT_EQ(a.generations.size(), 6u);  // 2 runs x 3 generations
  // every trial counted: ratings, the mean's, re-ratings, post-evaluations
  EXPECT_EQ(a.row.trials_done, 2 * (3 * 6 * 2 + 1 * 2 + 3 * 2 + 4));
  EXPECT_EQ(a.row.trials_done, a.row.trials_total);
}

TEST(Evolution, ControllersStayInRangeAndRunsChooseTheirBest) {
  json params = tinyParams();
  params["sigma0"] = 5;  // wide: genotypes far outside [-1, 1]
  const Study s = evolve(specOf(params), 2);
  for (const GenerationRow& g : s.generations) {
    EXPECT_TRUE(controllerInRange(g.best_so_far));
    ASSERT_TRUE(g.mean_values);
    EXPECT_TRUE(controllerInRange(*g.mean_values));
    EXPECT_LE(g.best, g.median);
    EXPECT_LE(g.best_so_far_fitness, g.best);
    EXPECT_EQ(g.generation, g.state["generation"].get<int>());
    EXPECT_FALSE(g.mean_evaluation);  // evaluate_every is off
  }
  const json& runs = s.results["runs"];
  ASSERT_EQ(runs.size(), 2u);
  for (const json& r : runs) {
    EXPECT_EQ(r["post_evaluation"]["trials"], 4);
    EXPECT_EQ(r["stop_reason"], "max_generations");
    // best-ever: the best-rated candidate, and where it was rated
    EXPECT_EQ(r["chosen"]["method"], "best-ever");
    EXPECT_EQ(r["chosen"]["values"], r["best"]["values"]);
    EXPECT_EQ(r["chosen"]["candidate"]["rating"], r["best"]["fitness"]);
    const int g = r["chosen"]["candidate"]["generation"];
    EXPECT_GE(g, 1);
    EXPECT_LE(g, 3);
    const json& post = r["post_evaluation"];
    EXPECT_LE(post["fitness_ci95"][0].get<double>(), post["mean_fitness"].get<double>());
    EXPECT_GE(post["fitness_ci95"][1].get<double>(), post["mean_fitness"].get<double>());
    EXPECT_LE(post["success_ci95"][0].get<double>(), post["mean_success"].get<double>());
    EXPECT_GE(post["success_ci95"][1].get<double>(), post["mean_success"].get<double>());
    EXPECT_EQ(r["learning_curve"], json::array());
  }
  const int best = s.results["final_controller"]["run"];
  EXPECT_EQ(s.results["final_controller"]["values"], runs[best]["chosen"]["values"]);
  EXPECT_LE(runs[best]["post_evaluation"]["mean_fitness"].get<double>(),
            runs[1 - best]["post_evaluation"]["mean_fitness"].get<double>());
}

TEST(Evolution, SelectionMeanPostEvaluatesTheFinalDistributionMean) {
  json params = tinyParams();
  params["selection"] = "mean";
  params["runs"] = 1;
  const json spec = specOf(params);
  const Study s = evolve(spec, 2);
  const json& run = s.results["runs"][0];
  EXPECT_EQ(run["chosen"]["method"], "mean");
  EXPECT_TRUE(run["chosen"]["candidate"].is_null());
  ASSERT_EQ(s.generations.size(), 3u);
  EXPECT_EQ(run["chosen"]["values"], json(*s.generations.back().mean_values));
  const Controller mean = controllerFromGenotype(genotypeOf(cmaesStateFromJson(s.generations.back().state).mean));
  EXPECT_EQ(run["chosen"]["values"], json(mean));
  // its post-evaluation is of that controller, on the post-evaluation trials
  const EvolutionStudy study(configOf(spec));
  const auto [f, success] = rate(study.config(), 4, [&](int t) { return study.postTrial(0, t, mean); });
  EXPECT_DOUBLE_EQ(run["post_evaluation"]["mean_fitness"].get<double>(), f);
  EXPECT_DOUBLE_EQ(run["post_evaluation"]["mean_success"].get<double>(), success);
}

TEST(Evolution, SelectionReevaluateReratesTheTopCandidatesOnTheSameFreshTrials) {
  json params = tinyParams();
  params["selection"] = "reevaluate";
  params["reevaluate_top"] = 4;
  params["reevaluate_trials"] = 3;
  params["runs"] = 1;
  const json spec = specOf(params);
  const Study s = evolve(spec, 2);
  const json& run = s.results["runs"][0];
  const json& re = run["chosen"]["reevaluated"];
  ASSERT_EQ(re.size(), 4u);
  // the four best ratings of the run, best first, the first being the run's best
  EXPECT_EQ(re[0]["rating"], run["best"]["fitness"]);
  for (std::size_t k = 1; k < re.size(); ++k) EXPECT_LE(re[k - 1]["rating"].get<double>(), re[k]["rating"].get<double>());
  // each re-rating is the candidate on the re-rating trials, as run here
  const EvolutionStudy study(configOf(spec));
  std::size_t lowest = 0;
  for (std::size_t k = 1; k < re.size(); ++k)
    if (re[k]["mean_fitness"].get<double>() < re[lowest]["mean_fitness"].get<double>()) lowest = k;
  const Genotype chosen = run["chosen"]["genotype"].get<Genotype>();
  const auto [f, success] = rate(study.config(), 3, [&](int t) {
    return study.reevaluationTrial(0, t, controllerFromGenotype(chosen));
  });
  EXPECT_DOUBLE_EQ(re[lowest]["mean_fitness"].get<double>(), f);
  EXPECT_DOUBLE_EQ(re[lowest]["mean_success"].get<double>(), success);
  EXPECT_EQ(run["chosen"]["candidate"]["generation"], re[lowest]["generation"]);
  EXPECT_EQ(run["chosen"]["candidate"]["candidate"], re[lowest]["candidate"]);
  EXPECT_EQ(s.results["final_controller"]["values"], run["chosen"]["values"]);
}

// reevaluate_top beyond the candidates a run rates (2 x 3 here) re-rates them all, and the
// experiment's total counts those trials, not reevaluate_top's (it ended "done" at 12 %)
TEST(Evolution, ReevaluateTopBeyondTheCandidatesRatedReratesThemAllAndCountsThat) {
  json params = tinyParams();
  params.update({{"generations", 2}, {"population", 3}, {"trials", 1}, {"selection", "reevaluate"}, {"reevaluate_top", 100},
                 {"reevaluate_trials", 2}, {"runs", 1}, {"post_evaluations", 2}});
  const json spec = specOf(params);
  EXPECT_EQ(configOf(spec).totalTrials(), 2 * 3 * 1 + 6 * 2 + 2);
  const Study s = evolve(spec, 2);
  EXPECT_EQ(s.results["runs"][0]["chosen"]["reevaluated"].size(), 6u);
  EXPECT_EQ(s.row.trials_done, s.row.trials_total);
  EXPECT_EQ(s.row.trials_total, 20);
}

// CMA-ES stops a run whose ratings no longer change (tol_fun): the experiment's total is
// then the trials it ran, not the spec's (it ended "done" at 65 %)
TEST(Evolution, ARunStoppedEarlyCountsTheTrialsItRan) {
  json params = tinyParams();
  params.update({{"generations", 200}, {"population", 2}, {"sigma0", 1e-12}, {"trials", 1}, {"duration", 0.1}, {"runs", 2},
                 {"post_evaluations", 2}, {"selection", "reevaluate"}, {"reevaluate_top", 1000}, {"reevaluate_trials", 1}});
  const json spec = specOf(params);
  const long planned = configOf(spec).totalTrials();
  const Study s = evolve(spec, 2);
  EXPECT_EQ(s.row.status, Status::kDone);
  long ran = 0;
  for (const json& run : s.results["runs"]) {
    const int g = run["generations"].get<int>();
    EXPECT_LT(g, 200) << run["stop_reason"];
    ran += 2L * g + static_cast<long>(run["chosen"]["reevaluated"].size()) + 2;
    EXPECT_EQ(run["chosen"]["reevaluated"].size(), 2u * g);
  }
  EXPECT_EQ(s.row.trials_total, ran);
  EXPECT_EQ(s.row.trials_done, ran);
  EXPECT_LT(ran, planned);
}

TEST(Evolution, EvaluateEveryRatesTheMeanIntoALearningCurve) {
  json params = tinyParams();
  params["generations"] = 5;
  params["runs"] = 1;
  params["evaluate_every"] = 2;
  params["evaluate_trials"] = 3;
  const json spec = specOf(params);
  const Study s = evolve(spec, 2);
  const json& curve = s.results["runs"][0]["learning_curve"];
  ASSERT_EQ(curve.size(), 2u);  // after generations 2 and 4
  EXPECT_EQ(curve[0]["generation"], 2);
  EXPECT_EQ(curve[1]["generation"], 4);
  EXPECT_EQ(curve[1]["trials"], 3);
  // the point is the mean after that generation on the mean's own fresh trials
  const EvolutionStudy study(configOf(spec));
  const GenerationRow& g4 = s.generations[3];
  ASSERT_TRUE(g4.mean_evaluation);
  const auto [f, success] = rate(study.config(), 3, [&](int t) { return study.meanTrial(0, 4, t, *g4.mean_values); });
  EXPECT_DOUBLE_EQ(curve[1]["mean_fitness"].get<double>(), f);
  EXPECT_DOUBLE_EQ(curve[1]["mean_success"].get<double>(), success);
  EXPECT_EQ(s.row.trials_done, 5 * 6 * 2 + 2 * 3 + 4);
  // generations.csv: named columns, the mean's values and its rating where there is one
  std::istringstream csv(s.csv);
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("experiment_id,run,generation,generation_best,generation_median,generation_mean,sigma,"
                         "best_so_far_fitness,best_so_far_v0,",
                         0),
            0u);
  EXPECT_NE(header.find(",mean_v7,mean_eval_trials,mean_eval_fitness,mean_eval_success"), std::string::npos);
  std::vector<std::string> rows;
  while (std::getline(csv, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].substr(rows[0].size() - 3), ",,,");  // generation 1: not rated
  EXPECT_NE(rows[1].substr(rows[1].size() - 3), ",,,");
}

// Stopped after its second generation (while it rates the mean) and resumed by another
// pool, a study ends exactly as an uninterrupted one.
TEST(Evolution, AStudyResumedAfterAnyGenerationIsTheSame) {
  json params = tinyParams();
  params["generations"] = 4;
  params["selection"] = "reevaluate";
  params["reevaluate_top"] = 3;
  params["reevaluate_trials"] = 2;
  params["evaluate_every"] = 1;
  params["evaluate_trials"] = 2;
  const json spec = specOf(params);
  const Study full = evolve(spec, 2);
  for (int stop_after : {2, 5}) {
    Storage storage(":memory:");
    long id = 0;
    {
      PoolOptions o;
      o.workers = 2;
      Pool pool(storage, o);
      std::mutex m;
      std::condition_variable cv;
      int generations = 0;
      pool.subscribe([&](const Event& e) {
        if (e.type != Event::Type::kGeneration) return;
        std::lock_guard<std::mutex> lock(m);
        ++generations;
        cv.notify_all();
      });
      id = pool.submit(spec);
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return generations >= stop_after; });
      lock.unlock();
      pool.shutdown();  // whatever is in flight is dropped; the committed prefix stays
    }
    ASSERT_LT(storage.experiment(id)->trials_done, full.row.trials_total);
    {
      Pool pool(storage);
      pool.resume(id);
      ASSERT_EQ(pool.wait(id), Status::kDone);
    }
    const Study again = read(storage, id);
    EXPECT_EQ(again.csv, full.csv) << "stopped after " << stop_after;
    EXPECT_EQ(again.results["runs"].dump(), full.results["runs"].dump());
    EXPECT_EQ(again.results["final_controller"], full.results["final_controller"]);
  }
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

TEST(Evolution, KeepBestKeepsTheBestRatedEarlierFirst) {
  std::vector<RatedCandidate> top;
  const std::vector<Eigen::VectorXd> x(3, Eigen::VectorXd::Zero(8));
  keepBest(top, 1, x, {5, 3, 4}, 2);
  keepBest(top, 2, x, {3, 9, 1}, 2);
  ASSERT_EQ(top.size(), 2u);
  EXPECT_EQ(top[0].fitness, 1);
  EXPECT_EQ(top[0].generation, 2);
  EXPECT_EQ(top[1].fitness, 3);
  EXPECT_EQ(top[1].generation, 1);  // the tie goes to the earlier one
}

TEST(Evolution, ParamsValidationNamesEveryField) {
  try {
    parseEvolutionParams(json{{"scenario", "mixed"}, {"generations", 0}, {"population", 1}, {"sigma0", -1},
                              {"selection", "luckiest"}, {"evaluate_every", -1}, {"reevaluate_top", 0},
                              {"bogus", true}},
                         nullptr, 1);
    FAIL();
  } catch (const ValidationError& e) {
    std::map<std::string, std::string> p;
    for (const auto& x : e.problems()) p[x.pointer] = x.problem;
    EXPECT_TRUE(p.count("/params/scenario"));
    EXPECT_TRUE(p.count("/params/generations"));
    EXPECT_TRUE(p.count("/params/population"));
    EXPECT_TRUE(p.count("/params/evaluate_every"));
    EXPECT_TRUE(p.count("/params/reevaluate_top"));
    EXPECT_TRUE(p.count("/params/bogus"));
    EXPECT_NE(p["/params/selection"].find("\"reevaluate\""), std::string::npos) << p["/params/selection"];
  }
  EXPECT_THROW(parseEvolutionParams(json{{"scenario", "active"}, {"active", 3}}, nullptr, 1), ValidationError);
  const EvolutionSpec s = parseEvolutionParams(json{{"scenario", "passive"}}, nullptr, 1);
  EXPECT_EQ(s.config.active, 0);
  EXPECT_EQ(s.config.passive, 10);
  EXPECT_EQ(s.config.generations, 500);
  EXPECT_EQ(s.config.runs, 30);
  EXPECT_EQ(s.config.selection, Selection::kBestEver);
  EXPECT_EQ(s.config.evaluate_every, 0);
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
  const json world = {{"init_region", {{"side", 80}, {"center", {{"x", 150}, {"y", 0}}}}}};
  const json params = {{"scenario", "combined"}, {"generations", 15}, {"population", 10}, {"trials", 3},
                       {"duration", 120},        {"runs", 1},         {"post_evaluations", 10}};
  const json spec = specOf(params, world, 1);
  const Study s = evolve(spec, 2);
  ASSERT_EQ(s.generations.size(), 15u);
  EXPECT_LT(s.generations.back().best_so_far_fitness, 0.5 * s.generations.front().mean);

  // herdlab simulate's path: the evolved controller against all zeros, same seeds
  const EvolutionConfig c = configOf(spec);
  auto meanF = [&](const Controller& ctrl) {
    SimulateRequest req;
    req.world = c.world;
    req.controller = ControllerRef{"", ctrl};
    req.duration_s = 120;
    req.trials = 30;
    req.seed = 77;
    return simulate(req, 2).summary["mean_fitness"].get<double>();
  };
  EXPECT_LT(meanF(s.results["final_controller"]["values"].get<Controller>()), meanF(Controller{}));
}

}  // namespace
}  // namespace herdlab::jobs
