// `herdlab run` as a user runs it, and the crash-safety tests: a run killed with SIGKILL
// at random points and started again ends with the same bytes as an uninterrupted one.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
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

// Kills `herdlab run` at `kills` random points, then lets it finish; compares every CSV
// with an uninterrupted run's and checks that the last run recomputed nothing committed.
void crashAndCompare(const json& spec_json, const std::vector<std::string>& files, int kills, int max_ms) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "spec.json", spec_json);
  const ProcessResult ref = herdlabRun({spec, "--db", dir + "/ref.db", "--csv", dir + "/ref"});
  ASSERT_EQ(ref.exit_code, 0) << ref.err;

  std::mt19937 rng(20261214);
  std::uniform_int_distribution<int> when(150, max_ms);
  int killed = 0;
  std::string points;
  for (int k = 0; k < kills; ++k) {
    const int ms = when(rng);
    const ProcessResult r = runProcessKilledAfter({HERDLAB_BIN, "run", spec, "--db", dir + "/crash.db", "--csv", dir + "/crash"}, ms);
    if (r.exit_code == 128 + 9) ++killed;
    points += ' ';
    points += std::to_string(ms);
    points += r.exit_code == 128 + 9 ? " ms" : " ms (finished first)";
  }
  EXPECT_GE(killed, 1) << "no run was killed before it finished: the experiment is too small";
  const ProcessResult last = herdlabRun({spec, "--db", dir + "/crash.db", "--csv", dir + "/crash"});
  ASSERT_EQ(last.exit_code, 0) << last.err;
  const long committed = parseLong(last.err, "(\\d+) of \\d+ trials committed");
  const long total = parseLong(last.err, "\\d+ of (\\d+) trials committed");
  const long ran = parseLong(last.err, "ran (\\d+) trials");
  EXPECT_GT(committed, 0) << "the killed runs committed nothing: kill later" << last.err;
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
  std::cerr << "[ crash ] killed at" << points << "; the last run found " << committed << " of " << total
            << " trials committed and ran " << ran << "\n";
  const json results = json::parse(last.out);
  EXPECT_EQ(results["experiment"]["id"], 1);
}

TEST(RunCliCrash, SweepResumesToIdenticalCsv) {
  crashAndCompare({{"kind", "sweep"}, {"seed", 5},
                   {"params", {{"controllers", {"A+P", "P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}},
                               {"trials", 60}, {"duration", 100}}}},
                  {"trials.csv", "cells.csv"}, 3, 900);
}

TEST(RunCliCrash, EvolutionResumesFromTheLastGeneration) {
  crashAndCompare({{"kind", "evolution"}, {"seed", 5},
                   {"params", {{"generations", 8}, {"population", 6}, {"trials", 3}, {"duration", 100}, {"runs", 2},
                               {"post_evaluations", 10}}}},
                  {"trials.csv", "generations.csv"}, 3, 900);
}

}  // namespace
}  // namespace herdlab::testing
