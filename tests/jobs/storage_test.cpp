#include "herdlab/jobs/storage/storage.h"

#include <gtest/gtest.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <functional>
#include <thread>

#include "herdlab/jobs/storage/migrations.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/storage/sqlite.h"
#include "../temp_dir.h"

namespace herdlab::jobs {
namespace {

std::string tempDb() {
  return herdlab::testing::makeTempDir("herdlab-storage-") + "/sub/h.db";  // parent directories are created
}

// The path of a new database as the schema of `version` left it (migrations 1 to
// `version`, in order), with the rows `fill` puts in it.
std::string oldDatabase(int version, const std::function<void(Database&)>& fill) {
  const std::string path = tempDb();
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  Database db(path);
  for (int m = 0; m < version; ++m) db.exec(migrations().at(static_cast<std::size_t>(m)).sql);
  db.exec("PRAGMA user_version = " + std::to_string(version));
  fill(db);
  return path;
}


// A full disk is its own error (the API answers it 507), not an internal one.
TEST(Sqlite, AFullDiskIsDiskFull) {
  const std::string path = tempDb();
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  Database db(path);
  db.exec("PRAGMA max_page_count = 3");  // as if the disk held three pages
  db.exec("CREATE TABLE t (x TEXT)");
  EXPECT_THROW(
      {
        for (int i = 0; i < 100; ++i) db.exec("INSERT INTO t VALUES (hex(randomblob(1000)))");
      },
      DiskFull);
}

TEST(Storage, MigratesSeedsPresetsAndReopens) {
  const std::string path = tempDb();
  long id = 0;
  {
    Storage s(path);
    EXPECT_EQ(s.integrityCheck(), "ok");
    ASSERT_EQ(s.controllers().size(), 3u);
    EXPECT_EQ(s.controller("A+P")->source, "preset");
    EXPECT_EQ(s.controller("P")->values[0], 0.997);
    id = s.createExperiment("x", "evaluation", {{"kind", "evaluation"}}, {{"kind", "evaluation"}}, "h1", 4, nullptr);
  }
  Storage again(path);  // migrations are not applied twice; data stays
  EXPECT_EQ(again.experiment(id)->name, "x");
  EXPECT_EQ(again.experiment(id)->status, Status::kQueued);
  EXPECT_EQ(again.controllers().size(), 3u);
  Database raw(path);
  Statement v(raw, "PRAGMA user_version");
  v.step();
  EXPECT_EQ(v.columnInt(0), Storage::schemaVersion());
  Statement mode(raw, "PRAGMA journal_mode");
  mode.step();
  EXPECT_EQ(mode.columnText(0), "wal");
}

TEST(Storage, ADatabaseOfTheFirstSchemaIsMigratedWithItsData) {
  // as the first release left it: migration 1 only, one running experiment
  const std::string path = oldDatabase(1, [](Database& old) {
    old.exec("INSERT INTO experiments (name, kind, spec, resolved, spec_hash, status, created_at, started_at, trials_total, "
             "trials_done) VALUES ('old', 'ratio', '{}', '{}', 'h', 'running', '2026-12-01T00:00:00.000Z', "
             "'2026-12-01T00:00:00.000Z', 10, 4)");
  });
  ASSERT_GE(Storage::schemaVersion(), 2);
  Storage s(path);
  const ExperimentRow e = *s.experiment(1);
  EXPECT_EQ(e.name, "old");
  EXPECT_EQ(e.trials_done, 4);
  EXPECT_EQ(e.resumed_at, "");  // not resumed by this version yet
  s.setStatus(1, Status::kRunning);
  EXPECT_EQ(s.experiment(1)->resumed_done, 4);
}

TEST(Storage, ATrialCannotBeStoredTwice) {
  Storage s(tempDb());
  const long id = s.createExperiment("x", "evaluation", {}, {}, "h", 2, nullptr);
  TrialRow t{0, 0, 18446744073709551615ULL, 0.5, std::nullopt, 12.5, ""};
  s.commitTrials(id, {t}, 1);
  EXPECT_THROW(s.commitTrials(id, {TrialRow{0, 1, 1, 0, 3.0, 1, ""}, t}, 2), SqliteError);
  // the failed batch left nothing behind: the transaction rolled back whole
  const auto rows = s.trials(id);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].seed, 18446744073709551615ULL);  // 64-bit seeds survive exactly
  EXPECT_FALSE(rows[0].completion_time.has_value());
  EXPECT_EQ(s.experiment(id)->trials_done, 1);
}

TEST(Storage, TheListsAggregatesFollowTheCommittedTrialsAndGenerations) {
  Storage s(tempDb());
  const long id = s.createExperiment("x", "ratio", {}, {}, "h", 6, nullptr);
  EXPECT_EQ(s.experiment(id)->stored_trials, 0);
  EXPECT_FALSE(s.experiment(id)->mean_success.has_value());
  s.commitTrials(id, {TrialRow{0, 0, 1, 1.0, 100.0, 1, ""}, TrialRow{0, 1, 2, 0.5, std::nullopt, 2, ""}}, 2);
  s.commitTrials(id, {TrialRow{1, 0, 3, 1.0, 300.0, 1, ""}, TrialRow{1, 1, 4, 0.9, 200.0, 1, ""}}, 4);
  ExperimentRow e = *s.experiment(id);
  EXPECT_EQ(e.stored_trials, 4);
  EXPECT_DOUBLE_EQ(*e.mean_success, 3.4 / 4);
  EXPECT_DOUBLE_EQ(*e.completed_share, 0.75);
  // the median is computed when the experiment ends, over every stored trial
  EXPECT_FALSE(e.median_current);
  s.setStatus(id, Status::kRunning);
  s.setStatus(id, Status::kCancelled);
  e = *s.experiment(id);
  ASSERT_TRUE(e.median_current);
  EXPECT_DOUBLE_EQ(*e.median_completion_time, 250.0);  // 100, 200, 300, never
  // the same over the listing, sorted by it
  ExperimentFilter f;
  f.sort = "median_completion_time";
  ASSERT_EQ(s.experiments(f).size(), 1u);
  EXPECT_DOUBLE_EQ(*s.experiments(f)[0].median_completion_time, 250.0);
  // more trials (resumed): the median is not shown until it is computed again
  s.commitTrials(id, {TrialRow{2, 0, 5, 0.0, std::nullopt, 9, ""}}, 5);
  EXPECT_FALSE(s.experiment(id)->median_current);
  EXPECT_FALSE(s.experiment(id)->median_completion_time.has_value());
  s.setStatus(id, Status::kDone);
  EXPECT_DOUBLE_EQ(*s.experiment(id)->median_completion_time, 300.0);  // 100, 200, 300, never, never
  // an evolution's best F: the lowest of its generations
  const long evo = s.createExperiment("e", "evolution", {}, {}, "h2", 10, nullptr);
  EXPECT_FALSE(s.experiment(evo)->best_fitness.has_value());
  GenerationRow g;
  g.run = 0, g.generation = 1, g.best = 5e9, g.state = nlohmann::json::object();
  s.commitGeneration(evo, g, 5);
  g.run = 1, g.best = 2e9;
  s.commitGeneration(evo, g, 10);
  g.run = 0, g.generation = 2, g.best = 3e9;
  s.commitGeneration(evo, g, 15);
  EXPECT_DOUBLE_EQ(*s.experiment(evo)->best_fitness, 2e9);
}

TEST(Storage, TrialsOfUnfinishedCellsSkipTheFinishedOnes) {
  Storage s(tempDb());
  const long id = s.createExperiment("x", "ratio", {}, {}, "h", 10, nullptr);
  std::vector<TrialRow> rows;
  for (int cell = 0; cell < 5; ++cell)
    for (int trial = 0; trial < 2; ++trial) rows.push_back(TrialRow{cell, trial, 1, 1.0, 10.0, 1, ""});
  s.commitTrials(id, rows, 10);
  EXPECT_EQ(s.trialsOfUnfinishedCells(id).size(), 10u);
  for (int cell : {1, 3}) s.putCell(id, CellRow{cell, nlohmann::ordered_json::object(), {}});
  std::vector<int> cells;
  for (const TrialRow& t : s.trialsOfUnfinishedCells(id)) cells.push_back(t.cell);
  EXPECT_EQ(cells, (std::vector<int>{0, 0, 2, 2, 4, 4}));
  for (int cell : {0, 2, 4}) s.putCell(id, CellRow{cell, nlohmann::ordered_json::object(), {}});
  EXPECT_TRUE(s.trialsOfUnfinishedCells(id).empty());
  EXPECT_TRUE(s.trialsOfUnfinishedCells(id + 1).empty());  // none stored
}

TEST(Storage, TransactionRollsBackUnlessCommitted) {
  Database db(":memory:");
  db.exec("CREATE TABLE t (x INTEGER)");
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1)");
  }  // destroyed without commit
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (2)");
    tx.commit();
    EXPECT_THROW(tx.commit(), SqliteError);
  }
  Statement s(db, "SELECT group_concat(x) FROM t");
  s.step();
  EXPECT_EQ(s.columnText(0), "2");
  EXPECT_THROW(Statement(db, "SELECT nonsense FROM nowhere"), SqliteError);
}

TEST(Storage, StatusTimestampsFilterDelete) {
  Storage s(tempDb());
  const long a = s.createExperiment("alpha run", "ratio", {}, {}, "ha", 10, nullptr);
  const long b = s.createExperiment("beta", "speed", {}, {}, "hb", 10, nullptr);
  s.setStatus(a, Status::kRunning);
  EXPECT_FALSE(s.experiment(a)->started_at.empty());
  s.setStatus(a, Status::kFailed, "boom");
  EXPECT_EQ(s.experiment(a)->error, "boom");
  EXPECT_FALSE(s.experiment(a)->finished_at.empty());
  ExperimentFilter f;
  f.kind = "speed";
  ASSERT_EQ(s.experiments(f).size(), 1u);
  EXPECT_EQ(s.experiments(f)[0].id, b);
  ExperimentFilter g;
  g.name_contains = "pha r";
  EXPECT_EQ(s.countExperiments(g), 1);
  EXPECT_EQ(s.experiments({}).front().id, b);  // newest first
  EXPECT_EQ(s.unfinished(), std::vector<long>{b});
  EXPECT_EQ(s.findByHash("ha"), a);
  s.commitTrials(a, {TrialRow{0, 0, 1, 0, std::nullopt, 1, ""}}, 1);
  EXPECT_TRUE(s.deleteExperiment(a));
  EXPECT_FALSE(s.deleteExperiment(a));
  EXPECT_TRUE(s.trials(a).empty());  // cascaded
  EXPECT_EQ(s.countByStatus()["queued"], 1);
}

TEST(Storage, OneClaimPerExperimentUntilItsHolderLetsGo) {
  const std::string path = tempDb();
  Storage a(path), b(path);  // as two processes on one database
  std::optional<ExperimentClaim> first = a.claim(1);
  ASSERT_TRUE(first);
  EXPECT_FALSE(b.claim(1));  // taken
  EXPECT_FALSE(a.claim(1));  // even from the same process
  EXPECT_TRUE(b.claim(2));   // another experiment is free
  first.reset();
  EXPECT_TRUE(b.claim(1));
  Storage memory(":memory:");
  EXPECT_TRUE(memory.claim(1));
}

TEST(Storage, EtaCountsOnlyTheTimeSinceTheLastResume) {
  Storage s(tempDb());
  const long id = s.createExperiment("x", "evaluation", {{"kind", "evaluation"}}, {{"kind", "evaluation"}}, "h", 200,
                                     {{"wall_seconds", 100.0}});
  EXPECT_EQ(*etaSeconds(*s.experiment(id)), 100.0);  // the estimate, before any trial
  s.setStatus(id, Status::kRunning);
  std::vector<TrialRow> rows(100);
  for (int i = 0; i < 100; ++i) rows[i].trial = i;
  s.commitTrials(id, rows, 100);
  // the process stops; another takes it up later
  s.setStatus(id, Status::kRunning);
  ExperimentRow e = *s.experiment(id);
  EXPECT_EQ(e.resumed_done, 100);
  EXPECT_GE(e.resumed_at, e.started_at);
  EXPECT_EQ(*etaSeconds(e), 100.0 * 100 / 200);  // none since the resume: the estimate's share
  // 50 trials in the 10 s since the resume, 50 left: 10 s, however long ago it first started
  e.trials_done = 150;
  e.started_at = "2026-12-01T12:00:00.000Z";
  e.resumed_at = "2026-12-14T12:00:00.000Z";
  std::tm tm{};
  strptime("2026-12-14T12:00:10", "%Y-%m-%dT%H:%M:%S", &tm);
  EXPECT_DOUBLE_EQ(*etaSeconds(e, static_cast<double>(timegm(&tm))), 10.0);
  e.resumed_at.clear();  // an older database: from the first start
  e.resumed_done = 0;
  EXPECT_GT(*etaSeconds(e, static_cast<double>(timegm(&tm))), 1000.0);
}

TEST(Storage, ControllerNamesAreUnique) {
  Storage s(tempDb());
  EXPECT_TRUE(s.addController({"mine", {0, 0, 0, 0, 0, 0, 0, 1}, "stored", std::nullopt, "", ""}));
  EXPECT_FALSE(s.addController({"mine", {1, 1, 1, 1, 1, 1, 1, 1}, "stored", std::nullopt, "", ""}));
  EXPECT_EQ(s.controller("mine")->values[7], 1.0);
  EXPECT_EQ(s.controller("mine")->values[0], 0.0);
  EXPECT_FALSE(s.controller("A")->experiment_id.has_value());
}

// Deleting the newest experiment handed its id to the next one.
TEST(Storage, IdsAreNeverReusedAfterADelete) {
  const std::string path = tempDb();
  long newest = 0;
  {
    Storage s(path);
    s.createExperiment("a", "ratio", {}, {}, "ha", 1, nullptr);
    newest = s.createExperiment("b", "ratio", {}, {}, "hb", 1, nullptr);
    ASSERT_TRUE(s.deleteExperiment(newest));
    EXPECT_EQ(s.createExperiment("c", "ratio", {}, {}, "hc", 1, nullptr), newest + 1);
    ASSERT_TRUE(s.deleteExperiment(newest + 1));
  }
  Storage again(path);  // remembered across processes too
  EXPECT_EQ(again.createExperiment("d", "ratio", {}, {}, "hd", 1, nullptr), newest + 2);
}

// Migration 3 rebuilds the experiments table: every row keeps its id and everything that
// points to it (trials, an evolved controller), and the largest id is never given again.
TEST(Storage, MigrationToUniqueIdsKeepsEveryRowAndReference) {
  // as schema version 2 left it: experiments 1 and 5 (2 to 4 were deleted), with trials
  const std::string path = oldDatabase(2, [](Database& old) {
    for (const char* id : {"1", "5"})
      old.exec(std::string("INSERT INTO experiments (id, name, kind, spec, resolved, spec_hash, status, created_at, "
                           "trials_total, trials_done, resumed_done) VALUES (") + id +
               ", 'e', 'ratio', '{}', '{}', 'h', 'done', '2026-12-01T00:00:00.000Z', 2, 2, 2)");
    old.exec("INSERT INTO trials VALUES (5, 0, 0, '7', 1, 3.5, 10, NULL), (5, 0, 1, '8', 0.5, NULL, 20, NULL)");
    old.exec("INSERT INTO controllers VALUES ('evolved-5', '[0,0,0,0,0,0,0,0]', 'evolved', 5, '', '2026-12-01T00:00:00.000Z')");
  });
  Storage s(path);
  EXPECT_EQ(s.integrityCheck(), "ok");
  EXPECT_EQ(s.experiment(1)->name, "e");
  EXPECT_EQ(s.experiment(5)->trials_done, 2);
  EXPECT_EQ(s.experiment(5)->resumed_done, 2);
  ASSERT_EQ(s.trials(5).size(), 2u);
  EXPECT_EQ(s.trials(5)[1].seed, 8u);
  EXPECT_EQ(s.controller("evolved-5")->experiment_id, 5);
  ASSERT_TRUE(s.deleteExperiment(5));
  EXPECT_TRUE(s.trials(5).empty());  // foreign keys are back on: deleting still cascades
  EXPECT_FALSE(s.controller("evolved-5")->experiment_id.has_value());
  EXPECT_EQ(s.createExperiment("new", "ratio", {}, {}, "hn", 1, nullptr), 6);
}

// Migration 4 adds provenance: rows stored before keep everything and have none; a new
// experiment records this build's.
TEST(Storage, ProvenanceIsRecordedForNewExperimentsAndUnknownForOldOnes) {
  const std::string path = oldDatabase(3, [](Database& old) {
    old.exec("INSERT INTO experiments (name, kind, spec, resolved, spec_hash, status, created_at, trials_total, trials_done) "
             "VALUES ('old', 'ratio', '{}', '{\"kind\": \"ratio\"}', 'h', 'done', '2026-12-01T00:00:00.000Z', 2, 2)");
  });
  Storage s(path);
  EXPECT_EQ(s.integrityCheck(), "ok");
  const ExperimentRow old = *s.experiment(1);
  EXPECT_EQ(old.name, "old");
  EXPECT_EQ(old.trials_done, 2);
  EXPECT_EQ(old.resolved["kind"], "ratio");
  EXPECT_FALSE(old.provenance.has_value());
  const long id = s.createExperiment("new", "ratio", {}, {}, "hn", 1, nullptr);
  ASSERT_TRUE(s.experiment(id)->provenance.has_value());
  EXPECT_EQ(*s.experiment(id)->provenance, thisBuild());
  EXPECT_FALSE(thisBuild().herdlab_version.empty());
  EXPECT_FALSE(thisBuild().git_commit.empty());  // a commit, or "unknown" outside a git checkout
  EXPECT_NE(thisBuild().box2d_version.find("2."), std::string::npos);
  EXPECT_FALSE(thisBuild().compiler.empty());
}

// Another process holding the database (`BEGIN EXCLUSIVE` in the
// sqlite3 shell) made writes fail at once with SQL text. A write now waits for it.
TEST(Storage, AWriteWaitsForABusyDatabaseThenSaysItIsBusy) {
  const std::string path = tempDb();
  Storage s(path, StorageOptions{std::chrono::milliseconds(400)});
  const long id = s.createExperiment("x", "ratio", {}, {}, "h", 1, nullptr);
  Database other(path);
  other.exec("BEGIN EXCLUSIVE");
  // released within the wait: the write goes through
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    other.exec("COMMIT");
  });
  s.setStatus(id, Status::kRunning);
  release.join();
  EXPECT_EQ(s.experiment(id)->status, Status::kRunning);
  // held for longer: DatabaseBusy, after about the wait, and nothing written
  other.exec("BEGIN EXCLUSIVE");
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(s.setStatus(id, Status::kDone), DatabaseBusy);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(400));
  other.exec("ROLLBACK");
  EXPECT_EQ(s.experiment(id)->status, Status::kRunning);
}

// Migration 9 keys cost observations by their worker count: those stored before (workers
// 0) stay, and correct no pool's estimates.
TEST(Storage, CostObservationsFromBeforeTheWorkerKeyCorrectNothing) {
  const std::string path = oldDatabase(8, [](Database& old) {
    old.exec("INSERT INTO cost_observations (experiment_id, machine, binary, calibrated_at, observed_at, trials, cpu_seconds, "
             "model_seconds) VALUES (1, 'm', 'b', 'c', '2026-12-18T00:00:00.000Z', 10, 3.0, 2.0)");
  });
  Storage s(path);
  EXPECT_EQ(s.integrityCheck(), "ok");
  EXPECT_TRUE(s.costRatios("m", "b", "c", 2, 10).empty());
  EXPECT_EQ(s.costRatios("m", "b", "c", 0, 10), std::vector<double>{1.5});  // kept
  s.addCostObservation({2, "m", "b", "c", 2, 10, 4.0, 2.0});
  s.addCostObservation({3, "m", "b", "c", 2, 10, 2.5, 2.0});
  s.addCostObservation({4, "m", "b", "c", 1, 10, 9.0, 2.0});
  EXPECT_EQ(s.costRatios("m", "b", "c", 2, 10), (std::vector<double>{1.25, 2.0}));  // newest first
  EXPECT_EQ(s.costRatios("m", "b", "c", 2, 1), std::vector<double>{1.25});
  EXPECT_EQ(s.costRatios("m", "b", "c", 1, 10), std::vector<double>{4.5});
  EXPECT_TRUE(s.costRatios("m", "b", "another", 2, 10).empty());
}

}  // namespace
}  // namespace herdlab::jobs
