// The cost model (jobs/cost_model.h): its arithmetic on the reference table, the machine's
// calibration stored once in the database, and what an experiment took stored beside it.
#include "herdlab/jobs/estimate/calibration.h"
#include "herdlab/jobs/estimate/correction.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "herdlab/jobs/estimate/reference.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <condition_variable>

#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "../temp_dir.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

std::string costDb() { return herdlab::testing::makeTempDir("herdlab-cost-") + "/h.db"; }

Calibration flat(double factor) {
  Calibration c;
  c.machine = "test";
  c.binary = "test";
  c.measured_at = "2026-12-16T00:00:00.000Z";
  c.bodies = {13, 125};
  c.factors = {factor, factor};
  return c;
}

TEST(CostModel, ScalesTheReferenceByThisMachinesFactor) {
  const TrialShape s{5, 10, 10, 900, false};
  EXPECT_DOUBLE_EQ(CostModel(flat(2.0)).trialSeconds(s), 2.0 * CostModel::referenceSeconds(s));
  // between calibration sizes the factor is interpolated in the body count
  Calibration c = flat(1.0);
  c.factors = {1.0, 3.0};
  const TrialShape mid{9, 30, 30, 900, false};  // 69 bodies: half way from 13 to 125
  EXPECT_NEAR(CostModel(c).trialSeconds(mid), 2.0 * CostModel::referenceSeconds(mid), 1e-12);
  // outside them the nearest one holds
  EXPECT_DOUBLE_EQ(CostModel(c).trialSeconds({3, 2, 2, 900, false}), CostModel::referenceSeconds({3, 2, 2, 900, false}));
}

TEST(CostModel, CostGrowsWithTimeAndBodies) {
  for (const bool evolving : {false, true}) {
    double last = 0;
    for (const double d : {10.0, 25.0, 60.0, 300.0, 1000.0, 1500.0, 3000.0}) {
      const double c = CostModel::referenceSeconds({3, 5, 5, d, evolving});
      EXPECT_GT(c, last) << d;
      last = c;
    }
    EXPECT_LT(CostModel::referenceSeconds({3, 5, 5, 1500, evolving}), CostModel::referenceSeconds({25, 50, 50, 1500, evolving}));
    EXPECT_LT(CostModel::referenceSeconds({5, 10, 10, 1500, evolving}), CostModel::referenceSeconds({5, 40, 40, 1500, evolving}));
  }
  // proportional before the first checkpoint (25 s), the last segment's rate after 1500 s
  const TrialShape at25{3, 5, 5, 25, false}, at12{3, 5, 5, 12.5, false};
  EXPECT_NEAR(CostModel::referenceSeconds(at12), CostModel::referenceSeconds(at25) / 2, 1e-12);
  const double c1200 = CostModel::referenceSeconds({3, 5, 5, 1200, false});
  const double c1500 = CostModel::referenceSeconds({3, 5, 5, 1500, false});
  const double c3000 = CostModel::referenceSeconds({3, 5, 5, 3000, false});
  EXPECT_NEAR(c3000 - c1500, 5 * (c1500 - c1200), 1e-9);
  // herded elements (A+P) cost more than elements left spread by a first generation
  EXPECT_GT(CostModel::referenceSeconds({3, 5, 5, 600, false}), CostModel::referenceSeconds({3, 5, 5, 600, true}));
}

TEST(CostModel, EachPublishedControllerHasItsOwnProfile) {
  // measured (bench/cost_table): each has a table of its own (P leaves a 5 + 5 world spread
  // far longer than A+P does; with Enki's contacts that costs about the same)
  EXPECT_EQ(costProfileOf(*findPreset("A")), CostProfile::kA);
  EXPECT_EQ(costProfileOf(*findPreset("P")), CostProfile::kP);
  EXPECT_EQ(costProfileOf(*findPreset("A+P")), CostProfile::kAP);
  EXPECT_EQ(costProfileOf(Controller{0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8}), CostProfile::kAP);
  TrialShape ap{3, 5, 5, 600, false}, p = ap;
  p.controller = CostProfile::kP;
  EXPECT_NE(CostModel::referenceSeconds(p), CostModel::referenceSeconds(ap));
  TrialShape a = ap;
  a.controller = CostProfile::kA;
  EXPECT_NE(CostModel::referenceSeconds(a), CostModel::referenceSeconds(ap));
}

TEST(CostModel, SensorNoiseAndElementSpeedScaleTheCost) {
  const TrialShape clean{3, 5, 5, 600, false};
  EXPECT_DOUBLE_EQ(CostModel::worldFactor(clean), 1.0);
  // false element readings at every step: the shepherds never herd, the world stays spread
  // and nothing touches (cheaper, if not by much with Enki's contacts)
  TrialShape blind = clean;
  blind.world.sensor_noise.element_fp = 1.0;
  EXPECT_LT(CostModel::worldFactor(blind), 0.8);
  EXPECT_NEAR(CostModel::referenceSeconds(blind), CostModel::worldFactor(blind) * CostModel::referenceSeconds(clean), 1e-12);
  // a level between the table's is between its neighbours' factors
  TrialShape a = clean, b = clean, mid = clean;
  a.world.sensor_noise.goal_fp = 0.2;
  b.world.sensor_noise.goal_fp = 0.4;
  mid.world.sensor_noise.goal_fp = 0.3;
  EXPECT_NEAR(CostModel::worldFactor(mid), (CostModel::worldFactor(a) + CostModel::worldFactor(b)) / 2, 1e-12);
  // the table's conditions are the noise analysis's: each sensor's fp, fn or none
  for (int c = 0; c < ReferenceAxes::kNoiseConditions; ++c) {
    const SensorNoiseConfig sn = ReferenceAxes::noiseCondition(c, 0.5);
    EXPECT_TRUE(sn.any()) << c;
    EXPECT_FALSE(sn.goal_fp > 0 && sn.goal_fn > 0) << c;
    EXPECT_FALSE(sn.element_fp > 0 && sn.element_fn > 0) << c;
  }
  // the element speed matters only where there are active elements
  TrialShape still = clean, passive{3, 0, 10, 600, false};
  still.world.active.speed = 0;
  passive.world.active.speed = 0;
  EXPECT_NE(CostModel::worldFactor(still), 1.0);
  EXPECT_DOUBLE_EQ(CostModel::worldFactor(passive), 1.0);
}

TEST(CostModel, AnEvolutionCostsMoreAsItsCandidatesLearnToHerd) {
  const CostModel model(flat(1.0));
  auto wallPerTrial = [&](int generations, int evaluate_every, int trials = 2) {
    json params = {{"generations", generations}, {"population", 10}, {"trials", trials}, {"duration", 600}, {"runs", 1},
                   {"post_evaluations", 0}, {"evaluate_every", evaluate_every}};
    const ExperimentSpec spec = parseSpec({{"kind", "evolution"}, {"params", params}});
    return estimate(spec, 1, model).wall_s / (generations * 10 * trials);
  };
  const double first = model.trialSeconds({3, 5, 5, 600, true}), herds = model.trialSeconds({3, 5, 5, 600, false});
  ASSERT_LT(first, herds);
  // generation 1 of 10 x 2 trials is costed at its middle, half a generation learnt
  EXPECT_NEAR(wallPerTrial(1, 0), first + (herds - first) * 0.5 / herdingGenerations(2, 0.5), 1e-9);
  // a long evolution is costed nearly as a herding controller's trials
  EXPECT_GT(wallPerTrial(300, 0, 20), 0.9 * herds + 0.1 * first);
  EXPECT_GT(wallPerTrial(20, 0), wallPerTrial(5, 0));
  // it learns faster the more trials rate a candidate: 20 generations of 20 trials per rating
  // herd more than 20 of 2
  EXPECT_GT(wallPerTrial(20, 0, 20), wallPerTrial(20, 0, 2) + 0.2 * (herds - first));
  // the fit: 17 generations with the published 20 trials per rating, 36 with 3
  EXPECT_NEAR(herdingGenerations(20, 0.5), 17, 1e-9);
  EXPECT_NEAR(herdingGenerations(3, 0.5), 36.3, 0.1);
  // fleeing elements are learnt later (twice as late), pushed ones a little later (1.4x)
  EXPECT_NEAR(herdingGenerations(3, 1.0) / herdingGenerations(3, 0.5), 2.0, 1e-9);
  EXPECT_NEAR(herdingGenerations(3, 0.0) / herdingGenerations(3, 0.5), 1.4, 1e-9);
  // and the estimate uses the spec's own share: a passive-only evolution's first generation
  const double passive_first = model.trialSeconds({3, 0, 10, 600, true}),
               passive_herds = model.trialSeconds({3, 0, 10, 600, false});
  json passive = {{"generations", 1}, {"population", 10}, {"trials", 2}, {"duration", 600}, {"runs", 1},
                  {"post_evaluations", 0}, {"scenario", "passive"}};
  EXPECT_NEAR(estimate(parseSpec({{"kind", "evolution"}, {"params", passive}}), 1, model).wall_s / 20,
              passive_first + (passive_herds - passive_first) * 0.5 / herdingGenerations(2, 0.0), 1e-9);
  // the mean's ratings (a learning curve) are costed too: 4 ratings of 20 trials (of 400 rated)
  EXPECT_GT((wallPerTrial(20, 5) - wallPerTrial(20, 0)) * 400, 0.999 * 80 * first);
  // the chosen controller's post-evaluation herds as much as the run had learnt to: as A+P
  // after a long run, nearly as a first generation after a short one
  auto postPerTrial = [&](int generations) {
    json params = {{"generations", generations}, {"population", 10}, {"trials", 20}, {"duration", 600}, {"runs", 1},
                   {"post_evaluations", 0}};
    const double without = estimate(parseSpec({{"kind", "evolution"}, {"params", params}}), 1, model).wall_s;
    params["post_evaluations"] = 100;
    return (estimate(parseSpec({{"kind", "evolution"}, {"params", params}}), 1, model).wall_s - without) / 100;
  };
  EXPECT_NEAR(postPerTrial(100), herds, 1e-9);
  EXPECT_NEAR(postPerTrial(1), first + (herds - first) / herdingGenerations(20, 0.5), 1e-9);
  EXPECT_LT(postPerTrial(1), first + 0.1 * (herds - first));
}

TEST(CostModel, EstimateAddsTheCellsAndSharesThemOutOverWorkers) {
  const ExperimentSpec spec = parseSpec({{"kind", "generalization"},
                                         {"params", {{"controllers", {"A+P"}}, {"scenarios", {"combined"}}, {"shepherds", {3, 10}},
                                                     {"elements", {10, 40}}, {"trials", 7}, {"duration", 450}}}});
  const CostModel model(flat(1.5));
  double sum = 0;
  for (const Cell& c : spec.cells) sum += 7 * model.trialSeconds({c.shepherds, c.active, c.passive, 450, false});
  EXPECT_NEAR(estimate(spec, 1, model).wall_s, sum, 1e-9);
  // a noise analysis's cells are costed with their noise: P under element false positives
  const ExperimentSpec noisy = parseSpec({{"kind", "noise"},
                                          {"params", {{"controllers", {"P"}}, {"scenarios", {"combined"}},
                                                      {"conditions", {{{"goal", "none"}, {"element", "fp"}}}},
                                                      {"levels", {0, 1}}, {"trials", 3}, {"duration", 600}}}});
  ASSERT_EQ(noisy.cells.size(), 2u);
  TrialShape p0{3, 5, 5, 600, false, CostProfile::kP}, p1 = p0;
  p1.world.sensor_noise.element_fp = 1;
  EXPECT_NEAR(estimate(noisy, 1, model).wall_s, 3 * (model.trialSeconds(p0) + model.trialSeconds(p1)), 1e-9);
  EXPECT_NEAR(estimate(spec, 1, model).wall_s, sum, 1e-9);
  EXPECT_NEAR(estimate(spec, 2, model).wall_s, sum / (2 * model.calibration().two_worker_efficiency), 1e-9);
  EXPECT_EQ(estimate(spec, 2, model).trials, 28);
}

TEST(CostModel, ACalibrationReadsBackAndBadOnesAreRefused) {
  Calibration c = flat(1.25);
  c.factors = {1.25, 1.5};
  const Calibration back = Calibration::fromJson(c.toJson());
  EXPECT_EQ(back.toJson(), c.toJson());
  json bad = c.toJson();
  bad["factors"] = {1.0};
  EXPECT_THROW(Calibration::fromJson(bad), std::invalid_argument);
  bad["factors"] = {1.0, -2.0};
  EXPECT_THROW(Calibration::fromJson(bad), std::invalid_argument);
  EXPECT_THROW(Calibration::fromJson(json::object()), std::exception);
}

TEST(CostModel, MeasuredOncePerMachineAndBinaryThenReadFromTheDatabase) {
  const std::string path = costDb();
  Calibration first;
  {
    Storage s(path);
    EXPECT_FALSE(s.calibration(machineId(), binaryId()));
    first = costModelFor(s).calibration();
    EXPECT_EQ(first.machine, machineId());
    EXPECT_EQ(first.binary, binaryId());
    ASSERT_EQ(first.factors.size(), calibrationPoints().size());
    for (double f : first.factors) EXPECT_GT(f, 0);
  }
  Storage s(path);  // another process would find it too
  const std::optional<Calibration> stored = s.calibration(machineId(), binaryId());
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->toJson(), first.toJson());
  EXPECT_EQ(costModelFor(s).calibration().toJson(), first.toJson());
  // another binary (or machine) is not this one's
  EXPECT_FALSE(s.calibration(machineId(), "another build"));
  // herdlab calibrate measures again and replaces it
  const Calibration again = costModelFor(s, true).calibration();
  EXPECT_EQ(s.calibration(machineId(), binaryId())->toJson(), again.toJson());
}

TEST(CostModel, APoolCalibratesWithTheCalibratorItIsGiven) {
  Storage s(costDb());
  int asked = 0;
  PoolOptions o;
  o.calibrator = [&] {
    ++asked;
    Calibration c = flat(3.0);
    c.machine = machineId();
    c.binary = binaryId();
    return c;
  };
  Pool pool(s, o);
  const CostModel model = pool.costModel();
  EXPECT_EQ(asked, 1);
  ASSERT_FALSE(model.calibration().factors.empty());
  for (double f : model.calibration().factors) EXPECT_DOUBLE_EQ(f, 3.0);
  // stored for this machine and binary, and read back rather than measured again
  EXPECT_EQ(s.calibration(machineId(), binaryId())->toJson(), model.calibration().toJson());
  pool.costModel();
  EXPECT_EQ(asked, 1);
  // the estimate follows it: three times the reference machine's
  const ExperimentSpec spec = parseSpec({{"kind", "evaluation"}, {"params", {{"trials", 10}, {"duration", 100}}}});
  EXPECT_NEAR(estimate(spec, 1, model).wall_s, 3 * estimate(spec, 1, CostModel(flat(1.0))).wall_s, 1e-12);
}

TEST(CostModel, AnExperimentStoresTheWallTimeItRanBesideItsEstimate) {
  Storage s(costDb());
  const json spec = {{"kind", "evaluation"}, {"params", {{"trials", 6}, {"duration", 60}}}};
  const auto t0 = std::chrono::steady_clock::now();
  long id = 0;
  {
    Pool pool(s, PoolOptions{});
    id = pool.submit(spec);
    ASSERT_EQ(pool.wait(id), Status::kDone);
  }
  const double outside = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const ExperimentRow row = *s.experiment(id);
  ASSERT_TRUE(row.wall_seconds);
  EXPECT_GT(*row.wall_seconds, 0);
  EXPECT_LE(*row.wall_seconds, outside);
  const json j = experimentToJson(row);
  EXPECT_DOUBLE_EQ(j["wall_seconds"].get<double>(), *row.wall_seconds);
  EXPECT_DOUBLE_EQ(j["estimate_error"].get<double>(), row.estimate["wall_seconds"].get<double>() / *row.wall_seconds - 1);
  const auto pairs = s.estimatesAndActuals(20, 0.0);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_DOUBLE_EQ(pairs[0].second, *row.wall_seconds);
  EXPECT_TRUE(s.estimatesAndActuals(20, *row.wall_seconds + 1).empty());
  // run again (a resume): the time adds up, it does not start over
  s.setStatus(id, Status::kRunning);
  s.commitTrials(id, {}, row.trials_done);
  s.setStatus(id, Status::kDone);
  EXPECT_GE(*s.experiment(id)->wall_seconds, *row.wall_seconds);
  // an experiment that never ran has none
  const long queued = s.createExperiment("q", "evaluation", spec, spec, "h", 1, json::object());
  EXPECT_FALSE(s.experiment(queued)->wall_seconds);
  EXPECT_TRUE(experimentToJson(*s.experiment(queued))["estimate_error"].is_null());
}

TEST(CostModel, TheCorrectionIsTheMedianOfTheLastExperimentsWithinBounds) {
  EXPECT_DOUBLE_EQ(correctionFrom({}).factor, 1.0);
  EXPECT_EQ(correctionFrom({}).experiments, 0);
  EXPECT_DOUBLE_EQ(correctionFrom({1.2}).factor, 1.2);
  EXPECT_EQ(correctionFrom({1.2}).experiments, 1);
  EXPECT_DOUBLE_EQ(correctionFrom({1.3, 0.9, 1.1}).factor, 1.1);
  EXPECT_DOUBLE_EQ(correctionFrom({1.3, 0.9}).factor, 1.1);
  // the newest kCorrectionExperiments only (newest first): the 3.0s are older
  const CostCorrection recent = correctionFrom({1.0, 1.1, 1.2, 1.3, 1.4, 3.0, 3.0, 3.0, 3.0});
  EXPECT_DOUBLE_EQ(recent.factor, 1.2);
  EXPECT_EQ(recent.experiments, kCorrectionExperiments);
  // one odd experiment does not move the median far
  EXPECT_DOUBLE_EQ(correctionFrom({1.1, 1.0, 9.0}).factor, 1.1);
  // held within bounds; what is not a positive number is left out
  EXPECT_DOUBLE_EQ(correctionFrom({10.0}).factor, kCorrectionMax);
  EXPECT_DOUBLE_EQ(correctionFrom({0.01}).factor, kCorrectionMin);
  const CostCorrection odd = correctionFrom({std::nan(""), -1.0, 0.0, 1.25, INFINITY});
  EXPECT_DOUBLE_EQ(odd.factor, 1.25);
  EXPECT_EQ(odd.experiments, 1);
}

TEST(CostModel, TheCorrectionScalesEveryTrialAndTheEstimateSaysSo) {
  const TrialShape s{5, 10, 10, 900, false};
  const CostModel plain(flat(1.5)), corrected(flat(1.5), {1.2, 3});
  EXPECT_DOUBLE_EQ(corrected.trialSeconds(s), 1.2 * plain.trialSeconds(s));
  for (const json& spec : {json{{"kind", "ratio"}, {"params", {{"trials", 4}, {"duration", 300}}}},
                           json{{"kind", "evolution"}, {"params", {{"generations", 3}, {"population", 6}, {"trials", 2}}}}}) {
    const ExperimentSpec parsed = parseSpec(spec);
    const Estimate a = estimate(parsed, 2, plain), b = estimate(parsed, 2, corrected);
    EXPECT_NEAR(b.wall_s, 1.2 * a.wall_s, 1e-9 * a.wall_s) << spec.dump();
    EXPECT_DOUBLE_EQ(a.correction, 1.0);
    EXPECT_EQ(a.correction_from, 0);
    EXPECT_DOUBLE_EQ(b.correction, 1.2);
    EXPECT_EQ(b.correction_from, 3);
    const json j = estimateToJson(b);
    EXPECT_DOUBLE_EQ(j["correction"].get<double>(), 1.2);
    EXPECT_EQ(j["correction_from"], 3);
  }
}

// A calibration for this machine and binary that makes every trial `factor` times the
// reference, stored so that a pool uses it without measuring one.
Calibration storedHere(Storage& s, double factor, const std::string& measured_at = "2026-12-18T00:00:00.000Z") {
  Calibration c = flat(factor);
  c.machine = machineId();
  c.binary = binaryId();
  c.measured_at = measured_at;
  s.saveCalibration(c);
  return c;
}

TEST(CostModel, FinishedSweepsCorrectTheNextEstimatesForTheirCalibration) {
  Storage s(costDb());
  // a calibration 200 times too slow: the model puts these trials at several CPU seconds,
  // which they do not take, so the observed ratio is far below the lower bound
  const Calibration c = storedHere(s, 200.0);
  const json spec = {{"kind", "evaluation"}, {"params", {{"trials", 24}, {"duration", 60}}}};
  const ExperimentSpec parsed = parseSpec(spec);
  // enough to be observed (its estimate's CPU time on one worker)
  ASSERT_GE(estimate(parsed, 1, CostModel(c)).wall_s, kCorrectionMinSeconds);
  {
    Pool pool(s, PoolOptions{});
    const Estimate before = estimate(parsed, 2, pool.costModel());
    EXPECT_EQ(before.correction_from, 0);
    const long id = pool.submit(spec);
    ASSERT_EQ(pool.wait(id), Status::kDone);
    const std::vector<double> ratios = s.costRatios(c.machine, c.binary, c.measured_at, 2, 10);
    ASSERT_EQ(ratios.size(), 1u);
    EXPECT_GT(ratios[0], 0);
    EXPECT_LT(ratios[0], kCorrectionMin);
    // the next estimate carries it, here and in a new process
    const Estimate after = estimate(parsed, 2, pool.costModel());
    EXPECT_EQ(after.correction_from, 1);
    EXPECT_DOUBLE_EQ(after.correction, kCorrectionMin);
    EXPECT_NEAR(after.wall_s, kCorrectionMin * before.wall_s, 1e-9 * before.wall_s);
    EXPECT_DOUBLE_EQ(correctedModelFor(s, 2).correction().factor, kCorrectionMin);
    EXPECT_EQ(costModelFor(s).correction().experiments, 0);  // the calibration alone
    // a two-worker run does not correct one-worker estimates (its cores were both busy)
    EXPECT_EQ(correctedModelFor(s, 1).correction().experiments, 0);
    // what the next experiment stored as its estimate says so too
    const long next = pool.submit(spec);
    EXPECT_EQ(s.experiment(next)->estimate["correction_from"], 1);
    ASSERT_EQ(pool.wait(next), Status::kDone);
    EXPECT_EQ(s.costRatios(c.machine, c.binary, c.measured_at, 2, 10).size(), 2u);
    // a new calibration (herdlab calibrate, from another process) starts without: the
    // observations were against the old one; the running pool takes it up
    const Calibration again = storedHere(s, 200.0, "2026-12-18T01:00:00.000Z");
    EXPECT_EQ(correctionFor(s, again, 2).experiments, 0);
    const CostModel now = pool.costModel();
    EXPECT_EQ(now.calibration().measured_at, again.measured_at);
    EXPECT_EQ(now.correction().experiments, 0);
    // and what it runs next is observed against the new one
    ASSERT_EQ(pool.wait(pool.submit(spec)), Status::kDone);
    EXPECT_EQ(s.costRatios(c.machine, c.binary, again.measured_at, 2, 10).size(), 1u);
    EXPECT_EQ(s.costRatios(c.machine, c.binary, c.measured_at, 2, 10).size(), 2u);
  }
  // nor does another binary's calibration of this machine see them
  Calibration other = c;
  other.binary = "another build";
  EXPECT_EQ(correctionFor(s, other, 2).experiments, 0);
}

TEST(CostModel, OnlyFinishedSweepsOfRealTrialsLongEnoughAreObserved) {
  Storage s(costDb());
  const Calibration c = storedHere(s, 200.0);
  auto observed = [&] { return s.costRatios(c.machine, c.binary, c.measured_at, 2, 100).size(); };
  {
    Pool pool(s, PoolOptions{});
    pool.costModel();
    // a sweep the model puts below kCorrectionMinSeconds (it times start-up as much as trials)
    ASSERT_EQ(pool.wait(pool.submit({{"kind", "evaluation"}, {"params", {{"trials", 1}, {"duration", 1}}}})), Status::kDone);
    EXPECT_EQ(observed(), 0u);
    // an evolution: its learning model's spread is not the machine's
    ASSERT_EQ(pool.wait(pool.submit({{"kind", "evolution"},
                                     {"params", {{"generations", 2}, {"population", 6}, {"trials", 2}, {"duration", 60},
                                                 {"post_evaluations", 4}}}})),
              Status::kDone);
    EXPECT_EQ(observed(), 0u);
    // a sweep cancelled once trials the model puts at more than kCorrectionMinSeconds are done
    std::mutex m;
    std::condition_variable cv;
    long done = 0;
    const int token = pool.subscribe([&](const Event& e) {
      if (e.type != Event::Type::kProgress) return;
      std::lock_guard<std::mutex> lock(m);
      done = std::max(done, e.done);
      cv.notify_all();
    });
    const long long_one = pool.submit({{"kind", "evaluation"}, {"params", {{"trials", 400}, {"duration", 300}}}});
    bool progressed = false;
    {
      std::unique_lock<std::mutex> lock(m);
      progressed = cv.wait_for(lock, std::chrono::minutes(2), [&] { return done >= 2; });
    }
    pool.unsubscribe(token);  // before m, cv and done go
    ASSERT_TRUE(progressed) << "no progress in 2 minutes";
    ASSERT_GE(estimate(parseSpec({{"kind", "evaluation"}, {"params", {{"trials", 2}, {"duration", 300}}}}), 1, CostModel(c)).wall_s,
              kCorrectionMinSeconds);
    ASSERT_TRUE(pool.cancel(long_one));
    ASSERT_EQ(pool.wait(long_one), Status::kCancelled);
    EXPECT_EQ(observed(), 0u);
  }
  // trials run by a hook (as under MPI: other ranks' CPU is not this thread's)
  PoolOptions hooked;
  hooked.run_trial = [](int, const WorldConfig& w, const TrialSetup& t, const StopPredicate& stop) { return runTrial(w, t, stop); };
  Pool pool(s, hooked);
  pool.costModel();
  ASSERT_EQ(pool.wait(pool.submit({{"kind", "evaluation"}, {"params", {{"trials", 6}, {"duration", 60}}}})), Status::kDone);
  EXPECT_EQ(observed(), 0u);
}

TEST(CostModel, AnExperimentResumedByANewProcessIsObservedToo) {
  Storage s(costDb());
  const Calibration c = storedHere(s, 200.0);
  // stored and queued, as a process killed before running it leaves it
  const json spec = {{"kind", "evaluation"}, {"params", {{"trials", 24}, {"duration", 60}}}};
  const ExperimentSpec parsed = parseSpec(spec);
  const long id = s.createExperiment("resumed", "evaluation", spec, parsed.resolved, specHash(parsed.resolved),
                                     parsed.totalTrials(), json::object());
  Pool pool(s, PoolOptions{});  // nothing estimated in this process
  ASSERT_EQ(pool.resumeUnfinished(), 1);
  ASSERT_EQ(pool.wait(id), Status::kDone);
  EXPECT_EQ(s.costRatios(c.machine, c.binary, c.measured_at, 2, 10).size(), 1u);
}

}  // namespace
}  // namespace herdlab::jobs
