// The cost model (jobs/cost_model.h): its arithmetic on the reference table, the machine's
// calibration stored once in the database, and what an experiment took stored beside it.
#include "herdlab/jobs/running/cost_model.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

std::string tempDb() {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("herdlab-cost-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
                    ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  return (dir / "h.db").string();
}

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

TEST(CostModel, EstimateAddsTheCellsAndSharesThemOutOverWorkers) {
  const ExperimentSpec spec = parseSpec({{"kind", "generalization"},
                                         {"params", {{"controllers", {"A+P"}}, {"scenarios", {"combined"}}, {"shepherds", {3, 10}},
                                                     {"elements", {10, 40}}, {"trials", 7}, {"duration", 450}}}});
  const CostModel model(flat(1.5));
  double sum = 0;
  for (const Cell& c : spec.cells) sum += 7 * model.trialSeconds({c.shepherds, c.active, c.passive, 450, false});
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
  const std::string path = tempDb();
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

TEST(CostModel, AnExperimentStoresTheWallTimeItRanBesideItsEstimate) {
  Storage s(tempDb());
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

}  // namespace
}  // namespace herdlab::jobs
