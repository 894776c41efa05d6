// `herdlab run` as a user runs it, and the crash-safety tests: a run killed with SIGKILL
// at random points and started again ends with the same bytes as an uninterrupted one.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <regex>

#include "run_process.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string writeSpec(const std::string& dir, const std::string& name, const json& spec) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << spec.dump(2);
  return path;
}

ProcessResult herdlabRun(std::vector<std::string> args) {
  args.insert(args.begin(), {HERDLAB_BIN, "run"});
  return runProcess(args);
}

long parseLong(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return -1;
  return std::stol(m[1]);
}

TEST(RunCli, InvalidSpecListsEveryProblemAndWritesNothing) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "bad.json", {{"kind", "ratio"}, {"colour", "red"},
                                                       {"params", {{"active_counts", {1, 99}}, {"trials", -1}}}});
  const ProcessResult r = herdlabRun({spec, "--db", dir + "/x.db"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("/colour"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/params/active_counts/1"), std::string::npos);
  EXPECT_NE(r.err.find("/params/trials"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir + "/x.db"));
  std::ofstream(dir + "/broken.json") << "{\"kind\": ";
  EXPECT_EQ(herdlabRun({dir + "/broken.json", "--db", dir + "/x.db"}).exit_code, 2);
  EXPECT_EQ(herdlabRun({dir + "/missing.json"}).exit_code, 2);
}

TEST(RunCli, EstimateOnly) {
  const std::string dir = makeTempDir();
  const ProcessResult r = herdlabRun({writeSpec(dir, "g.json", {{"kind", "generalization"}}), "--estimate", "--db", dir + "/x.db"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json e = json::parse(r.out);
  EXPECT_EQ(e["trials"], 45000);
  EXPECT_EQ(e["simulated_seconds"], 45000.0 * 1500);
  EXPECT_GT(e["wall_seconds"].get<double>(), 0);
  EXPECT_FALSE(fs::exists(dir + "/x.db"));
}

TEST(RunCli, WritesResultsAndReusesAFinishedExperiment) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "s.json", {{"kind", "speed"}, {"params", {{"controllers", {"A"}}, {"active_speeds", {0.5, 1}}, {"trials", 3}, {"duration", 10}}}});
  const ProcessResult a = herdlabRun({spec, "--db", dir + "/h.db", "--csv", dir + "/csv", "--out", dir + "/r.json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const json results = json::parse(a.out);
  EXPECT_EQ(results["experiment"]["status"], "done");
  EXPECT_EQ(results["cells"].size(), 2u);
  EXPECT_EQ(json::parse(readFile(dir + "/r.json")), results);
  EXPECT_EQ(readFile(dir + "/csv/trials.csv").substr(0, 53), "experiment_id,kind,cell,controller,scenario,m,n_a,n_p");
  // the same spec again: nothing is recomputed
  const ProcessResult b = herdlabRun({spec, "--db", dir + "/h.db"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(parseLong(b.err, "ran (\\d+) trials"), 0);
  EXPECT_EQ(json::parse(b.out)["cells"], results["cells"]);
}

// trials_done of experiment 1 in a database another process is writing (WAL: readers
// do not block it); -1 while there is none
long committedTrials(const std::string& db_path) {
  sqlite3* db = nullptr;
  long done = -1;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 1000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT trials_done FROM experiments WHERE id = 1", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      done = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return done;
}

// Kills `herdlab run` with SIGKILL at `kills` random points (random numbers of committed
// trials, then a random 0-50 ms more, so a kill may land inside a transaction or a
// trial), then lets it finish; compares every CSV with an uninterrupted run's and checks
// that the last run recomputed nothing that was committed.
void crashAndCompare(const json& spec_json, const std::vector<std::string>& files, int kills, long total) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "spec.json", spec_json);
  const ProcessResult ref = herdlabRun({spec, "--db", dir + "/ref.db", "--csv", dir + "/ref"});
  ASSERT_EQ(ref.exit_code, 0) << ref.err;

  std::mt19937 rng(20261214);
  std::vector<long> thresholds;
  // up to 70 % of the way, so that the last killed run is still busy when killed
  for (int k = 0; k < kills; ++k) thresholds.push_back(1 + static_cast<long>(rng() % static_cast<unsigned>(total * 7 / 10)));
  std::sort(thresholds.begin(), thresholds.end());
  int killed = 0;
  std::string points;
  const std::string db = dir + "/crash.db";
  for (long threshold : thresholds) {
    const int extra_ms = static_cast<int>(rng() % 50);
    std::optional<std::chrono::steady_clock::time_point> reached;
    const ProcessResult r = runProcessKilledWhen({HERDLAB_BIN, "run", spec, "--db", db, "--csv", dir + "/crash"}, [&] {
      if (!reached && committedTrials(db) >= threshold) reached = std::chrono::steady_clock::now();
      return reached && std::chrono::steady_clock::now() - *reached >= std::chrono::milliseconds(extra_ms);
    });
    if (r.exit_code == 128 + 9) ++killed;
    points += ' ';
    points += std::to_string(threshold);
    if (r.exit_code != 128 + 9) points += " (finished first)";
  }
  EXPECT_GE(killed, kills - 1) << "runs finished before they were killed: the experiment is too small";
  const ProcessResult last = herdlabRun({spec, "--db", dir + "/crash.db", "--csv", dir + "/crash"});
  ASSERT_EQ(last.exit_code, 0) << last.err;
  const long committed = parseLong(last.err, "(\\d+) of \\d+ trials committed");
  const long total = parseLong(last.err, "\\d+ of (\\d+) trials committed");
  const long ran = parseLong(last.err, "ran (\\d+) trials");
  EXPECT_GE(committed, thresholds.back()) << last.err;
  EXPECT_EQ(ran, total - committed) << last.err;  // nothing committed was run again
  for (const std::string& f : files) {
    const std::string a = readFile(dir + "/ref/" + f), b = readFile(dir + "/crash/" + f);
    EXPECT_FALSE(a.empty()) << f;
    // the experiment ids differ only if the crashed runs created several: they must not
    EXPECT_EQ(a, b) << f << " differs after " << killed << " kills";
  }
  const ProcessResult check = runProcess({"/usr/bin/sqlite3", dir + "/crash.db", "PRAGMA integrity_check"});
  EXPECT_EQ(check.exit_code, 0) << check.err;
  EXPECT_EQ(check.out, "ok\n");
  std::cerr << "[ crash ] killed after committed trials" << points << "; the last run found " << committed << " of " << total
            << " trials committed and ran " << ran << "\n";
  const json results = json::parse(last.out);
  EXPECT_EQ(results["experiment"]["id"], 1);
}

TEST(RunCliCrash, SweepResumesToIdenticalCsv) {
  crashAndCompare({{"kind", "sweep"}, {"seed", 5},
                   {"params", {{"controllers", {"A+P", "P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}},
                               {"trials", 60}, {"duration", 100}}}},
                  {"trials.csv", "cells.csv"}, 3, 240);
}

TEST(RunCliCrash, EvolutionResumesFromTheLastGeneration) {
  crashAndCompare({{"kind", "evolution"}, {"seed", 5},
                   {"params", {{"generations", 8}, {"population", 6}, {"trials", 3}, {"duration", 100}, {"runs", 2},
                               {"post_evaluations", 10}}}},
                  {"trials.csv", "generations.csv"}, 3, 308);
}

}  // namespace
}  // namespace herdlab::testing
