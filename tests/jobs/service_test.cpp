// The experiments service: cancel, resume and delete as the routes and herdlab run share
// them, against a real pool and database; and a comparison read from storage.
#include "herdlab/jobs/service/experiments.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include "herdlab/jobs/estimate/calibration.h"

#include "herdlab/jobs/results/compare.h"
#include "herdlab/jobs/results/eta.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/results/stored.h"
#include "../temp_dir.h"

namespace herdlab::jobs {
namespace {

std::string serviceDb() { return herdlab::testing::makeTempDir("herdlab-service-") + "/h.db"; }

// a pool that takes this machine for the reference one rather than measuring it (the
// estimates are not what these tests are about)
PoolOptions referencePool() {
  PoolOptions o;
  o.calibrator = [] {
    Calibration c;
    c.machine = machineId();
    c.binary = binaryId();
    c.measured_at = Storage::now();
    c.bodies = {13, 125};
    c.factors = {1.0, 1.0};
    return c;
  };
  return o;
}

const nlohmann::json kLongService = {{"kind", "ratio"}, {"params", {{"trials", 200}, {"duration", 200}}}};
const nlohmann::json kShortService = {{"kind", "evaluation"}, {"params", {{"trials", 4}, {"duration", 5}}}};

TEST(Experiments, CancelResumeAndDeleteFollowTheStatus) {
  Storage s(serviceDb());
  Pool pool(s, referencePool());
  Experiments experiments(s, pool);
  const long id = pool.submit(kLongService);

  // running here: delete refused, resume refused, cancel stops it
  const auto removed = experiments.remove(id);
  ASSERT_FALSE(removed);
  EXPECT_EQ(removed.refusal().kind, Refusal::Kind::kConflict);
  EXPECT_NE(removed.refusal().message.find("cancel it first"), std::string::npos) << removed.refusal().message;
  const auto again = experiments.resume(id);
  ASSERT_FALSE(again);
  EXPECT_NE(again.refusal().message.find("in this process already"), std::string::npos) << again.refusal().message;
  const auto cancelled = experiments.cancel(id);
  ASSERT_TRUE(cancelled);
  EXPECT_TRUE(cancelled->stopping);
  EXPECT_EQ(pool.wait(id), Status::kCancelled);

  // cancelled: cancel refused, resume goes on from what was committed
  const auto twice = experiments.cancel(id);
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.refusal().message.find("cancelled already"), std::string::npos);
  const long committed = s.experiment(id)->trials_done;
  const auto resumed = experiments.resume(id);
  ASSERT_TRUE(resumed);
  EXPECT_EQ(resumed->before.trials_done, committed);
  EXPECT_TRUE(resumed->status == Status::kQueued || resumed->status == Status::kRunning);
  ASSERT_TRUE(experiments.cancel(id));
  EXPECT_EQ(pool.wait(id), Status::kCancelled);

  // final: deleted, then not found for all three
  ASSERT_TRUE(experiments.remove(id));
  EXPECT_FALSE(s.experiment(id));
  for (const Refusal& r : {experiments.cancel(id).refusal(), experiments.resume(id).refusal(), experiments.remove(id).refusal()}) {
    EXPECT_EQ(r.kind, Refusal::Kind::kNotFound);
    EXPECT_EQ(r.message, "no experiment " + std::to_string(id));
  }
}

TEST(Experiments, ADoneExperimentHasNothingToResumeAndOneNobodyRunsIsCancelledAtOnce) {
  const std::string db = serviceDb();
  long done = 0, queued = 0;
  {
    Storage s(db);
    Pool pool(s, referencePool());
    done = pool.submit(kShortService);
    ASSERT_EQ(pool.wait(done), Status::kDone);
  }
  {
    // an experiment stored as queued that no pool holds (its process went away)
    Storage s(db);
    PoolOptions o = referencePool();
    o.max_running = 1;
    Pool pool(s, o);
    queued = pool.submit(kShortService);
    pool.wait(queued);
  }
  Storage s(db);
  s.setStatus(queued, Status::kQueued);
  Pool pool(s, referencePool());
  Experiments experiments(s, pool);
  const auto resumed = experiments.resume(done);
  ASSERT_FALSE(resumed);
  EXPECT_NE(resumed.refusal().message.find("is done; there is nothing to resume"), std::string::npos);
  const auto cancelled = experiments.cancel(queued);
  ASSERT_TRUE(cancelled) << cancelled.refusal().message;
  EXPECT_FALSE(cancelled->stopping);  // nobody ran it: cancelled now
  EXPECT_EQ(s.experiment(queued)->status, Status::kCancelled);
}

TEST(StoredTrial, GivesTheTrialsOwnSetupOrSaysWhatIsMissing) {
  Storage s(serviceDb());
  Pool pool(s, referencePool());
  const long id = pool.submit(kShortService);
  ASSERT_EQ(pool.wait(id), Status::kDone);
  const ExperimentRow row = *s.experiment(id);
  const auto t = storedTrial(s, row, 0, 2, pool.controllerLookup());
  ASSERT_TRUE(t) << t.refusal().message;
  EXPECT_EQ(t->setup.seed, t->stored.seed);
  EXPECT_EQ(t->setup.duration_s, 5);
  EXPECT_EQ(t->stored.trial, 2);
  EXPECT_EQ(t->controller.name, "A+P");
  const auto no_trial = storedTrial(s, row, 0, 4, pool.controllerLookup());
  ASSERT_FALSE(no_trial);
  EXPECT_EQ(no_trial.refusal().kind, Refusal::Kind::kNotFound);
  EXPECT_NE(no_trial.refusal().message.find("no stored trial 4 in cell 0"), std::string::npos) << no_trial.refusal().message;
}

TEST(CompareExperiments, RefusesWhatItCannotCompareAndStopsWhenAbandoned) {
  Storage s(serviceDb());
  Pool pool(s, referencePool());
  const long a = pool.submit(kShortService), b = pool.submit(kShortService);
  ASSERT_EQ(pool.wait(a), Status::kDone);
  ASSERT_EQ(pool.wait(b), Status::kDone);
  const auto same = compareExperiments(s, pool.controllerLookup(), {{a, b}, {}}, {});
  ASSERT_TRUE(same) << same.refusal().message;
  ASSERT_EQ(same->cells.size(), 1u);
  EXPECT_EQ(same->cells[0]["a"]["trials"], 4);
  EXPECT_EQ(same->first, a);
  EXPECT_EQ(comparisonToJson(*same)["tests"], 1);
  const auto missing = compareExperiments(s, pool.controllerLookup(), {{a, 999}, {}}, {});
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.refusal().kind, Refusal::Kind::kNotFound);
  const auto no_cell = compareExperiments(s, pool.controllerLookup(), {{a}, {"A", "P"}}, {});
  ASSERT_FALSE(no_cell);
  EXPECT_EQ(no_cell.refusal().kind, Refusal::Kind::kInvalid);
  EXPECT_EQ(no_cell.refusal().field, "controllers");
  const auto gone = compareExperiments(s, pool.controllerLookup(), {{a, b}, {}}, [] { return true; });
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.refusal().kind, Refusal::Kind::kStopped);
}

ExperimentRow liveRow(long id, Status status, long done, long total, double estimate_s) {
  ExperimentRow e;
  e.id = id;
  e.status = status;
  e.trials_done = done;
  e.trials_total = total;
  e.estimate = {{"wall_seconds", estimate_s}};
  return e;
}

// the queued ones' ends, from the rows (as the server plans them)
std::map<long, double> queuedEtas(const std::vector<ExperimentRow>& running, const std::vector<ExperimentRow>& queued,
                                  int max_running, double pace) {
  return playOut(poolWork(running, queued, pace), max_running);
}

TEST(QueuedEtas, CountTheWorkRunningAndQueuedAheadAtThePoolsPace) {
  // A runs with 100 s of the pool left; B (10 s) and C (30 s) wait
  const std::vector<ExperimentRow> running = {liveRow(1, Status::kRunning, 0, 100, 100)};
  const std::vector<ExperimentRow> queued = {liveRow(2, Status::kQueued, 0, 10, 10), liveRow(3, Status::kQueued, 0, 30, 30)};
  // one at a time: each waits for everything ahead
  auto one = queuedEtas(running, queued, 1, 1.0);
  EXPECT_DOUBLE_EQ(one.at(2), 110);
  EXPECT_DOUBLE_EQ(one.at(3), 140);
  EXPECT_FALSE(one.count(1));  // a running one keeps its own ETA
  // four at once share the workers: B ends when 3 x 10 s have gone, C when its 30 s have
  // been had beside A
  auto four = queuedEtas(running, queued, 4, 1.0);
  EXPECT_DOUBLE_EQ(four.at(2), 30);
  EXPECT_DOUBLE_EQ(four.at(3), 30 + 2 * 20);
  // a pool twice as slow as calibrated: twice the time
  EXPECT_DOUBLE_EQ(queuedEtas(running, queued, 1, 2.0).at(3), 280);
  // half done: half the work left
  EXPECT_DOUBLE_EQ(queuedEtas({liveRow(1, Status::kRunning, 50, 100, 100)}, queued, 1, 1.0).at(2), 60);
}

TEST(QueuedEtas, WorkThatIsNoFiniteAmountIsLeftOutAndThePlayEnds) {
  const double inf = std::numeric_limits<double>::infinity();
  const auto ends = playOut({{1, 10, false}, {2, inf, true}, {3, std::nan(""), true}, {4, 5, true}}, 1);
  EXPECT_FALSE(ends.count(2));
  EXPECT_FALSE(ends.count(3));
  EXPECT_DOUBLE_EQ(ends.at(4), 15);
}

TEST(PoolPace, IsTheWallTimePerSecondOfEstimatedWork) {
  const double now = parseTime("2026-12-24T12:00:20.000Z").value();
  ExperimentRow a = liveRow(1, Status::kRunning, 50, 100, 10);  // 0.1 s a trial on the whole pool
  a.started_at = "2026-12-24T12:00:10.000Z";                 // 50 trials in 10 s: 5 s of estimated work
  PoolPace pace = poolPace({a}, now, 0);
  ASSERT_TRUE(pace.factor);
  EXPECT_DOUBLE_EQ(*pace.factor, 2.0);
  EXPECT_EQ(pace.experiments, 1);
  // two sharing the pool add up: the pool as calibrated
  ExperimentRow b = a;
  b.id = 2;
  pace = poolPace({a, b}, now, 0);
  EXPECT_DOUBLE_EQ(*pace.factor, 1.0);
  // the trials under way: two workers half way through one each, shared by the two
  // running: 50.5 trials each (10.1 s of estimated work in 10 s)
  EXPECT_DOUBLE_EQ(*poolPace({a, b}, now, 2).factor, 10 / 10.1);
  EXPECT_DOUBLE_EQ(*poolPace({a}, now, 2).factor, 10 / 5.1);
  // one that has just started shares the pool too, at the same rate: the pool as calibrated,
  // not twice as slow (before, the first one read as if it had the pool to itself)
  ExperimentRow fresh = b;
  fresh.started_at = "2026-12-24T12:00:18.000Z";
  fresh.trials_done = 2;
  EXPECT_DOUBLE_EQ(*poolPace({a, fresh}, now, 0).factor, 1.0);
  EXPECT_EQ(poolPace({a, fresh}, now, 0).experiments, 1);
  // since its last start (a resume), and only what has run long enough to tell
  a.resumed_at = "2026-12-24T12:00:18.000Z";
  a.resumed_done = 40;
  EXPECT_FALSE(poolPace({a}, now, 2).factor);
  EXPECT_FALSE(poolPace({}, now, 2).factor);
}

}  // namespace
}  // namespace herdlab::jobs
