// The worker pool end to end on real (tiny) experiments of every kind.
#include "herdlab/jobs/running/pool.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <sstream>
#include <thread>

#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/storage/sqlite.h"
#include "../temp_dir.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

std::string freshDb() { return herdlab::testing::makeTempDir("herdlab-pool-") + "/h.db"; }

struct Csv {
  std::string trials, cells, generations;
};

Csv csvOf(Storage& s, long id) {
  const ExperimentRow row = *s.experiment(id);
  const ExperimentSpec spec = parseSpec(row.resolved);
  std::ostringstream t, c, g;
  writeTrialsCsv(s, row, spec, t);
  if (spec.evolution) writeGenerationsCsv(s, row, g);
  else writeCellsCsv(s, row, spec, c);
  return {t.str(), c.str(), g.str()};
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// column `name` of every data row
std::vector<std::string> column(const std::string& csv, const std::string& name) {
  const auto ls = lines(csv);
  std::vector<std::string> header;
  std::istringstream h(ls.at(0));
  for (std::string c; std::getline(h, c, ',');) header.push_back(c);
  const auto idx = std::find(header.begin(), header.end(), name) - header.begin();
  std::vector<std::string> out;
  for (std::size_t i = 1; i < ls.size(); ++i) {
    std::istringstream r(ls[i]);
    std::string c;
    for (long k = 0; k <= idx; ++k) std::getline(r, c, ',');
    out.push_back(c);
  }
  return out;
}

long runToEnd(Storage& s, const json& spec, int workers = 2) {
  PoolOptions o;
  o.workers = workers;
  Pool pool(s, o);
  const long id = pool.submit(spec);
  EXPECT_EQ(pool.wait(id), Status::kDone) << s.experiment(id)->error;
  return id;
}

TEST(Pool, EveryKindEndToEnd) {
  Storage s(freshDb());
  struct Case {
    json spec;
    std::size_t cells;
    std::string header_vars;
  };
  const json tiny = {{"trials", 2}, {"duration", 5}};
  auto with = [&](json p) {
    p.update(tiny);
    return p;
  };
  const std::vector<Case> cases = {
      {{{"kind", "generalization"}, {"params", with({{"controllers", {"A"}}, {"scenarios", {"active", "combined"}}, {"shepherds", {2, 3}}, {"elements", {4}}})}}, 4, ""},
      {{{"kind", "ratio"}, {"params", with({{"controllers", {"P"}}, {"elements", 4}})}}, 5, ""},
      {{{"kind", "speed"}, {"params", with({{"controllers", {"A"}}, {"active_speeds", {0, 1}}})}}, 2, ",active_speed"},
      {{{"kind", "noise"}, {"params", with({{"controllers", {"A"}}, {"scenarios", {"passive"}}, {"levels", {0, 1}}})}}, 8, ",noise_goal,noise_element,p"},
      {{{"kind", "evaluation"}, {"params", with({})}}, 1, ""},
      {{{"kind", "sweep"}, {"params", with({{"controllers", {"A+P"}}, {"parameters", {{"motor_noise", {0, 0.1}}, {"init_region.side", {200}}}}})}}, 2, ",init_region.side,motor_noise"},
  };
  for (const Case& c : cases) {
    const long id = runToEnd(s, c.spec);
    const Csv csv = csvOf(s, id);
    const auto t = lines(csv.trials), cl = lines(csv.cells);
    EXPECT_EQ(t.at(0), "experiment_id,kind,cell,controller,scenario,m,n_a,n_p" + c.header_vars +
                           ",trial,seed,success,completion_time,fitness");
    EXPECT_EQ(cl.at(0), "experiment_id,kind,cell,controller,scenario,m,n_a,n_p" + c.header_vars +
                            ",trials,mean_success,std_success,completed,completion_q1,completion_median,completion_q3,mean_fitness");
    EXPECT_EQ(t.size(), 1 + 2 * c.cells) << c.spec.dump();
    EXPECT_EQ(cl.size(), 1 + c.cells) << c.spec.dump();
    const ExperimentRow row = *s.experiment(id);
    EXPECT_EQ(row.trials_done, row.trials_total);
    const json results = resultsToJson(s, row);
    EXPECT_EQ(results["cells"].size(), c.cells);
    EXPECT_EQ(results["spec"], row.resolved);
    // a cell's mean success is the mean of its trials'
    const auto success = column(csv.trials, "success");
    EXPECT_DOUBLE_EQ(results["cells"][0]["mean_success"].get<double>(), (std::stod(success[0]) + std::stod(success[1])) / 2);
  }
  // ratio: n_a + n_p = elements in every cell
  const auto na = column(csvOf(s, 2).cells, "n_a"), np = column(csvOf(s, 2).cells, "n_p");
  for (std::size_t i = 0; i < na.size(); ++i) EXPECT_EQ(std::stoi(na[i]) + std::stoi(np[i]), 4);
}

TEST(Pool, NothingMovesWhenNothingCanMove) {
  // shepherds standing still, active elements with speed 0: f(t) is the same every
  // second, so F over 20 s is exactly (1+...+20)/(1+...+10) = 210/55 times F over 10 s
  Storage s(freshDb());
  auto spec = [](int duration) {
    return json{{"kind", "speed"}, {"seed", 4},
                {"params", {{"controllers", {{0, 0, 0, 0, 0, 0, 0, 0}}}, {"active", 10}, {"passive", 0},
                            {"active_speeds", {0}}, {"trials", 3}, {"duration", duration}}}};
  };
  const auto f10 = column(csvOf(s, runToEnd(s, spec(10))).trials, "fitness");
  const auto f20 = column(csvOf(s, runToEnd(s, spec(20))).trials, "fitness");
  ASSERT_EQ(f10.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(std::stod(f20[i]) / std::stod(f10[i]), 210.0 / 55.0, 1e-12);
}

TEST(Pool, NoiseAtZeroEqualsNoNoise) {
  Storage s(freshDb());
  const json common = {{"trials", 3}, {"duration", 20}};
  json noise = {{"kind", "noise"}, {"seed", 8},
                {"params", {{"controllers", {"A+P"}}, {"scenarios", {"combined"}}, {"conditions", {{{"goal", "fp"}, {"element", "fn"}}}},
                            {"levels", {0, 0.5}}}}};
  json eval = {{"kind", "evaluation"}, {"seed", 8}, {"params", {{"controller", "A+P"}}}};
  noise["params"].update(common);
  eval["params"].update(common);
  const Csv n = csvOf(s, runToEnd(s, noise)), e = csvOf(s, runToEnd(s, eval));
  // cell 0 of both: same seeds, same setup
  const auto noisy = column(n.trials, "fitness");
  ASSERT_EQ(noisy.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(noisy.begin(), noisy.begin() + 3), column(e.trials, "fitness"));
  EXPECT_NE(noisy[3], noisy[0]);  // p = 0.5 does change things
}

TEST(Pool, OneTwoAndFourWorkersGiveIdenticalResults) {
  const json sweep = {{"kind", "sweep"}, {"seed", 12},
                      {"params", {{"controllers", {"A", "P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}}, {"trials", 4}, {"duration", 15}}}};
  const json evo = {{"kind", "evolution"}, {"seed", 12},
                    {"params", {{"generations", 3}, {"population", 5}, {"trials", 2}, {"duration", 10}, {"runs", 2}, {"post_evaluations", 3}}}};
  Storage one(freshDb()), two(freshDb()), four(freshDb());
  for (const json& spec : {sweep, evo}) {
    const Csv a = csvOf(one, runToEnd(one, spec, 1)), b = csvOf(two, runToEnd(two, spec, 2));
    // more workers than cores: the scheduler, the commits and the evolution's barriers
    // interleave every way (the ThreadSanitizer build runs this too)
    const Csv c = csvOf(four, runToEnd(four, spec, 4));
    EXPECT_EQ(a.trials, b.trials);
    EXPECT_EQ(a.cells, b.cells);
    EXPECT_EQ(a.generations, b.generations);
    EXPECT_EQ(a.trials, c.trials);
    EXPECT_EQ(a.cells, c.cells);
    EXPECT_EQ(a.generations, c.generations);
  }
  // the evolution's final controller was saved under a generated name
  const auto saved = one.controller("evolved-2");
  ASSERT_TRUE(saved.has_value());
  EXPECT_EQ(saved->source, "evolved");
  EXPECT_EQ(json(saved->values), resultsToJson(one, *one.experiment(2))["final_controller"]["values"]);
}

TEST(Pool, ASmallExperimentIsNotStarvedAndCancelStopsALongOne) {
  Storage s(freshDb());
  Pool pool(s, PoolOptions{});
  const long big = pool.submit({{"kind", "ratio"}, {"params", {{"trials", 200}, {"duration", 200}}}});  // 6,600 trials
  const long small = pool.submit({{"kind", "evaluation"}, {"params", {{"trials", 4}, {"duration", 50}}}});
  EXPECT_EQ(pool.wait(small), Status::kDone);
  EXPECT_EQ(s.experiment(big)->status, Status::kRunning);  // still far from done
  EXPECT_TRUE(pool.cancel(big));
  EXPECT_EQ(pool.wait(big), Status::kCancelled);
  const ExperimentRow row = *s.experiment(big);
  EXPECT_LT(row.trials_done, row.trials_total);
  EXPECT_EQ(static_cast<long>(s.trials(big).size()), row.trials_done);  // what finished stays stored
  EXPECT_FALSE(pool.cancel(big));
}

TEST(Pool, AFailingExperimentLeavesTheOthersRunning) {
  Storage s(freshDb());
  Pool pool(s, PoolOptions{});
  // a 20 cm square lies inside the goal object's exclusion disc: no body can be placed
  const long bad = pool.submit({{"kind", "evaluation"}, {"world", {{"init_region", {{"side", 20}}}}},
                                {"params", {{"shepherds", 1}, {"active", 1}, {"passive", 0}, {"trials", 3}, {"duration", 5}}}});
  const long good = pool.submit({{"kind", "evaluation"}, {"params", {{"trials", 3}, {"duration", 5}}}});
  EXPECT_EQ(pool.wait(bad), Status::kFailed);
  EXPECT_NE(s.experiment(bad)->error.find("could not place"), std::string::npos) << s.experiment(bad)->error;
  EXPECT_EQ(pool.wait(good), Status::kDone);
}

TEST(Pool, EventsReportProgressStatusAndGenerations) {
  Storage s(freshDb());
  Pool pool(s, PoolOptions{});
  std::mutex m;
  std::vector<Event> events;
  pool.subscribe([&](const Event& e) {
    std::lock_guard<std::mutex> lock(m);
    events.push_back(e);
  });
  const long id = pool.submit({{"kind", "evolution"},
                               {"params", {{"generations", 2}, {"population", 4}, {"trials", 1}, {"duration", 5}, {"runs", 1}, {"post_evaluations", 2}}}});
  ASSERT_EQ(pool.wait(id), Status::kDone);
  std::lock_guard<std::mutex> lock(m);
  int gens = 0, done = 0;
  long last = 0;
  for (const Event& e : events) {
    if (e.type == Event::Type::kGeneration) ++gens;
    if (e.type == Event::Type::kStatus && e.status == Status::kDone) ++done;
    if (e.type == Event::Type::kProgress) {
      EXPECT_GE(e.done, last);
      last = e.done;
    }
  }
  EXPECT_EQ(gens, 2);
  EXPECT_EQ(done, 1);
  EXPECT_EQ(last, 2 * 4 + 2);
}

// A job's lock was held across its commits and listener calls while the
// scheduler, under the pool's lock, waited for it in next(); one slow commit or listener
// held up every worker. Here a listener blocks on an evolution's first generation: the
// other worker must still finish a second experiment meanwhile.
TEST(Pool, ASlowListenerHoldsUpNoOtherExperiment) {
  Storage s(freshDb());
  PoolOptions o;
  o.workers = 2;
  Pool pool(s, o);
  std::mutex m;
  std::condition_variable cv;
  bool blocked = false, release = false;
  pool.subscribe([&](const Event& e) {
    if (e.type != Event::Type::kGeneration) return;
    std::unique_lock<std::mutex> lock(m);
    if (blocked) return;
    blocked = true;
    cv.notify_all();
    cv.wait_for(lock, std::chrono::seconds(60), [&] { return release; });  // bounded, should the test fail
  });
  const long evo = pool.submit({{"kind", "evolution"},
                                {"params", {{"generations", 4}, {"population", 4}, {"trials", 1}, {"duration", 5}, {"runs", 1}, {"post_evaluations", 2}}}});
  {
    std::unique_lock<std::mutex> lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(30), [&] { return blocked; }));
  }
  const long other = pool.submit({{"kind", "evaluation"}, {"params", {{"trials", 6}, {"duration", 5}}}});
  // wait() would block behind the stuck listener too if the scheduler did: poll storage
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (s.experiment(other)->status != Status::kDone && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(s.experiment(other)->status, Status::kDone);
  {
    std::lock_guard<std::mutex> lock(m);
    release = true;
  }
  cv.notify_all();
  EXPECT_EQ(pool.wait(evo), Status::kDone);
  EXPECT_EQ(s.generations(evo).size(), 4u);  // the queued commits all went in, in order
}

// A database another process held locked for longer than SQLite's
// busy timeout failed the running experiment for good. Now it waits: the experiment ends
// done, with the same bytes as one that was never held up.
TEST(Pool, ABusyDatabaseDelaysAnExperimentButNeverFailsIt) {
  const json sweep = {{"kind", "sweep"}, {"seed", 5},
                      {"params", {{"controllers", {"A", "P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}}, {"trials", 60}, {"duration", 10}}}};
  const json evo = {{"kind", "evolution"}, {"seed", 5},
                    {"params", {{"generations", 4}, {"population", 4}, {"trials", 1}, {"duration", 10}, {"runs", 2}, {"post_evaluations", 3}}}};
  Storage ref(freshDb());
  const Csv expected_sweep = csvOf(ref, runToEnd(ref, sweep)), expected_evo = csvOf(ref, runToEnd(ref, evo));

  const std::string path = freshDb();
  Storage s(path, StorageOptions{std::chrono::milliseconds(200)});  // gives up quickly: the pool must retry
  Pool pool(s, PoolOptions{});
  Database other(path);
  const long a = pool.submit(sweep), b = pool.submit(evo);
  // hold the database for 1.5 s, seven times the storage's own wait, once trials are committed
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (s.experiment(a)->trials_done == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  // the pool may be inside a commit just then (slow under a sanitizer): wait for the lock
  for (;;) {
    try {
      other.exec("BEGIN EXCLUSIVE");
      break;
    } catch (const std::exception&) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the pool never let go of the database";
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_FALSE(isFinal(s.experiment(a)->status));
  other.exec("COMMIT");
  EXPECT_EQ(pool.wait(a), Status::kDone) << s.experiment(a)->error;
  EXPECT_EQ(pool.wait(b), Status::kDone) << s.experiment(b)->error;
  // (both databases number them 1 and 2)
  const Csv got_sweep = csvOf(s, a), got_evo = csvOf(s, b);
  EXPECT_EQ(got_sweep.trials, expected_sweep.trials);
  EXPECT_EQ(got_sweep.cells, expected_sweep.cells);
  EXPECT_EQ(got_evo.trials, expected_evo.trials);
  EXPECT_EQ(got_evo.generations, expected_evo.generations);
}

// POST /trials runs its trials on the pool: the same outcomes as `herdlab simulate`,
// and a request given up (its client left) stops at once.
TEST(Pool, SynchronousTrialsRunOnTheWorkersAndStopWhenAbandoned) {
  Storage s(freshDb());
  Pool pool(s, PoolOptions{});
  SimulateRequest req = parseSimulateRequest({{"controller", "P"}, {"trials", 3}, {"duration", 20}, {"seed", 9}});
  const auto results = pool.runTrials(req.world, trialSetups(req));
  ASSERT_TRUE(results);
  EXPECT_EQ(summarize(req, *results).summary, simulate(req, 1).summary);

  // 10 x 1 h of a crowd (20 shepherds, 100 elements) would take minutes; abandoned after
  // 0.2 s it returns at once
  SimulateRequest long_req = parseSimulateRequest(
      {{"trials", 10}, {"duration", 3600}, {"shepherds", 20}, {"active", 50}, {"passive", 50}});
  const auto t0 = std::chrono::steady_clock::now();
  const auto gone = pool.runTrials(long_req.world, trialSetups(long_req),
                                   [&] { return std::chrono::steady_clock::now() - t0 > std::chrono::milliseconds(200); });
  EXPECT_FALSE(gone);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  // and the workers are free again
  EXPECT_TRUE(pool.runTrials(req.world, trialSetups(req)));
}

}  // namespace
}  // namespace herdlab::jobs
