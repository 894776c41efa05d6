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
#include <set>
#include <sstream>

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
  json file = json::parse(readFile(dir + "/r.json"));
  EXPECT_EQ(file["archive"]["format"], "herdlab-experiment");  // for herdlab import
  file.erase("archive");
  EXPECT_EQ(file, results);
  EXPECT_EQ(readFile(dir + "/csv/trials.csv").substr(0, 53), "experiment_id,kind,cell,controller,scenario,m,n_a,n_p");
  // the same spec again: nothing is recomputed
  const ProcessResult b = herdlabRun({spec, "--db", dir + "/h.db"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(parseLong(b.err, "ran (\\d+) trials"), 0);
  EXPECT_EQ(json::parse(b.out)["cells"], results["cells"]);
}

// ---- herdlab import: a run made elsewhere, loaded into another database ----

ProcessResult herdlabImport(const std::string& file, const std::string& db) {
  return runProcess({HERDLAB_BIN, "import", file, "--db", db});
}

// `doc` written into `dir` and imported into `db`: exit code 2, saying `expect`
void expectImportRefused(const std::string& dir, const std::string& db, const json& doc, const std::string& expect) {
  writeSpec(dir, "bad.json", doc);
  const ProcessResult r = herdlabImport(dir + "/bad.json", db);
  EXPECT_EQ(r.exit_code, 2) << expect << "\n" << r.err;
  EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
}

// Runs `spec` into one database with --out, imports the file into a fresh one, and
// compares the CSV files that each database gives.
void importMatches(const json& spec_json, const std::vector<std::string>& files) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "spec.json", spec_json);
  const ProcessResult a = herdlabRun({spec, "--db", dir + "/cluster.db", "--csv", dir + "/cluster", "--out", dir + "/results.json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const ProcessResult imp = herdlabImport(dir + "/results.json", dir + "/server.db");
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  EXPECT_EQ(imp.out, "1\n");
  EXPECT_NE(imp.err.find("experiment 1 (" + spec_json["kind"].get<std::string>() + ", \""), std::string::npos) << imp.err;
  EXPECT_EQ(imp.err.find("note:"), std::string::npos) << "made by this same build: " << imp.err;
  // herdlab run finds it there, finished: nothing is run, and the CSV files are the same
  const ProcessResult b = herdlabRun({spec, "--db", dir + "/server.db", "--csv", dir + "/server"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_NE(b.err.find("done already"), std::string::npos) << b.err;
  EXPECT_EQ(parseLong(b.err, "ran (\\d+) trials"), 0);
  for (const std::string& f : files) {
    const std::string x = readFile(dir + "/cluster/" + f), y = readFile(dir + "/server/" + f);
    EXPECT_GT(std::count(x.begin(), x.end(), '\n'), 2) << f;
    EXPECT_EQ(x, y) << f << " differs after the import";
  }
  json ra = json::parse(a.out), rb = json::parse(b.out);
  EXPECT_EQ(ra["experiment"]["created_at"], rb["experiment"]["created_at"]);  // the original's times
  EXPECT_EQ(ra["experiment"]["finished_at"], rb["experiment"]["finished_at"]);
  ra.erase("experiment");
  rb.erase("experiment");
  EXPECT_EQ(ra.dump(), rb.dump());
  // importing it again adds nothing
  const ProcessResult again = herdlabImport(dir + "/results.json", dir + "/server.db");
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("already"), std::string::npos) << again.err;
  const ProcessResult count = runProcess({"/usr/bin/sqlite3", dir + "/server.db", "SELECT count(*) FROM experiments"});
  EXPECT_EQ(count.out, "1\n");
}

TEST(ImportCli, SweepGivesTheSameCsvInTheOtherDatabase) {
  importMatches({{"kind", "ratio"}, {"seed", 8},
                 {"params", {{"controllers", {"A+P"}}, {"active_counts", {0, 5, 10}}, {"trials", 4}, {"duration", 30}}}},
                {"trials.csv", "cells.csv"});
}

TEST(ImportCli, EvolutionBringsItsGenerationsAndController) {
  importMatches({{"kind", "evolution"}, {"seed", 8},
                 {"params", {{"generations", 3}, {"population", 4}, {"trials", 2}, {"duration", 20}, {"runs", 2},
                             {"post_evaluations", 4}, {"controller_name", "imported-ctl"}}}},
                {"trials.csv", "generations.csv"});
}

// a run that CMA-ES stopped early: its archive's total is the trials it ran
TEST(ImportCli, AnEvolutionStoppedEarlyImportsWithTheTrialsItRan) {
  importMatches({{"kind", "evolution"}, {"seed", 8},
                 {"params", {{"generations", 200}, {"population", 2}, {"sigma0", 1e-12}, {"trials", 1}, {"duration", 0.1}, {"runs", 2},
                             {"post_evaluations", 2}}}},
                {"trials.csv", "generations.csv"});
}

TEST(ImportCli, BadFilesAreRefusedWithTheirProblemAndWriteNothing) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "spec.json", {{"kind", "speed"}, {"params", {{"controllers", {"A"}}, {"active_speeds", {1}}, {"trials", 3}, {"duration", 10}}}});
  ASSERT_EQ(herdlabRun({spec, "--db", dir + "/a.db", "--out", dir + "/r.json"}).exit_code, 0);
  const json good = json::parse(readFile(dir + "/r.json"));
  const std::string db = dir + "/target.db";
  auto refused = [&](const json& doc, const std::string& expect) { expectImportRefused(dir, db, doc, expect); };
  refused(json::parse(readFile(spec)), "/format: must be \"herdlab-experiment\"");  // a spec, not results
  json t = good;
  t["archive"]["trials"][1][0] = 7;
  refused(t, "/archive/trials/1: is not a trial of this spec");
  t = good;
  t["archive"]["trials"].erase(0);
  refused(t, "/archive/trials: holds 2 trials; the spec makes 3");
  t = good;
  t["archive"]["trials"][2][5] = "fast";
  refused(t, "/archive/trials/2: must be [cell, trial, seed");
  t = good;
  t["archive"]["experiment"]["resolved"]["params"]["trials"] = 4;
  refused(t, "/archive/experiment/spec_hash: does not match");
  // values no simulation gives, and cells that are not their trials' statistics
  t = good;
  t["archive"]["trials"][0][3] = 5.0;
  refused(t, "/archive/trials/0: has success 5.0, outside [0, 1] (the file was edited)");
  t = good;
  t["archive"]["trials"][1][4] = -7;
  refused(t, "/archive/trials/1: has completion time -7");
  t = good;
  t["archive"]["trials"][2][5] = -1e308;
  refused(t, "/archive/trials/2: has fitness");
  t = good;
  t["archive"]["trials"][0][2] = "12345";
  refused(t, "/archive/trials/0: has seed 12345; the spec gives this trial");
  t = good;
  t["archive"]["cells"][0][2] = t["archive"]["cells"][0][2].get<double>() + 0.25;
  refused(t, "/archive/cells/0: is not the statistics of cell 0's trials (the file was edited)");
  t = good;
  t["archive"]["experiment"]["status"] = "running";
  refused(t, "only a finished (done) experiment can be imported");
  std::ofstream(dir + "/broken.json") << "{\"archive\": ";
  EXPECT_EQ(herdlabImport(dir + "/broken.json", db).exit_code, 2);
  EXPECT_EQ(herdlabImport(dir + "/missing.json", db).exit_code, 2);
  EXPECT_FALSE(fs::exists(db));
}

// An evolution's archive holds together as its run made it: generations, post-evaluations,
// the final controller, and the experiment's own fields
TEST(ImportCli, AnEditedEvolutionArchiveIsRefused) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "spec.json", {{"kind", "evolution"}, {"seed", 3},
      {"params", {{"generations", 3}, {"population", 4}, {"trials", 1}, {"duration", 10}, {"runs", 2}, {"post_evaluations", 3}}}});
  ASSERT_EQ(herdlabRun({spec, "--db", dir + "/a.db", "--out", dir + "/r.json"}).exit_code, 0);
  const json good = json::parse(readFile(dir + "/r.json"));
  const std::string db = dir + "/target.db";
  auto refused = [&](const json& doc, const std::string& expect) { expectImportRefused(dir, db, doc, expect); };
  json t = good;
  t["archive"]["runs"][1]["post_evaluation"]["mean_fitness"] = 1.0;
  refused(t, "/archive/runs/1/post_evaluation: is not the statistics of run 1's trials");
  t = good;
  t["archive"]["controller"]["values"][0] = 0.123;
  refused(t, "/archive/controller/values: must be the choice of run");
  t = good;
  t["archive"]["controller"]["name"] = "..";
  refused(t, "/archive/controller/name");
  t = good;
  t["archive"]["generations"].erase(1);
  refused(t, "/archive/generations: must hold run 0's generations 1 .. 3 once each");
  t = good;
  t["archive"]["generations"].push_back(t["archive"]["generations"][0]);
  refused(t, "/archive/generations: run 0 generation 1 is not a generation of this study, or a repeated one");
  t = good;
  t["archive"]["experiment"]["created_at"] = "garbage";
  refused(t, "/archive/experiment/created_at: must be an ISO 8601 UTC time");
  t = good;
  t["archive"]["experiment"]["estimate"] = "x";
  refused(t, "/archive/experiment/estimate: must be an object or null");
  t = good;
  t["archive"]["experiment"]["name"] = "a\nb";
  refused(t, "/archive/experiment/name: must not hold control characters");
  EXPECT_FALSE(fs::exists(db));
  // and the file as written imports
  EXPECT_EQ(herdlabImport(dir + "/r.json", db).exit_code, 0);
}

// Provenance: `herdlab --version` names the build; the results and the archive record it;
// an archive made by another build imports with a note saying so, and keeps its own.
TEST(RunCli, ProvenanceIsRecordedAndAnotherBuildsArchiveIsNoted) {
  const ProcessResult version = runProcess({HERDLAB_BIN, "--version"});
  EXPECT_EQ(version.exit_code, 0) << version.err;
  EXPECT_EQ(version.out.rfind("herdlab ", 0), 0u) << version.out;
  EXPECT_NE(version.out.find("Box2D 2."), std::string::npos) << version.out;
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "e.json", {{"kind", "evaluation"}, {"params", {{"trials", 2}, {"duration", 5}}}});
  const ProcessResult run = herdlabRun({spec, "--db", dir + "/a.db", "--out", dir + "/results.json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  json results = json::parse(readFile(dir + "/results.json"));
  const json made = results["archive"]["experiment"]["provenance"];
  ASSERT_TRUE(made.is_object()) << results["archive"]["experiment"].dump();
  EXPECT_EQ(results["provenance"], made);
  EXPECT_EQ(results["experiment"]["provenance"], made);
  EXPECT_NE(version.out.find(made["git_commit"].get<std::string>()), std::string::npos) << version.out;
  // the same experiment from an older build
  results["archive"]["experiment"]["provenance"]["herdlab_version"] = "0.0.1";
  results["archive"]["experiment"]["provenance"]["git_commit"] = "0123456789ab";
  std::ofstream(dir + "/older.json") << results.dump();
  const ProcessResult imp = herdlabImport(dir + "/older.json", dir + "/b.db");
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  EXPECT_NE(imp.err.find("note: " + dir + "/older.json was made by herdlab 0.0.1 (commit 0123456789ab"), std::string::npos)
      << imp.err;
  const ProcessResult again = herdlabRun({spec, "--db", dir + "/b.db"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["experiment"]["provenance"]["herdlab_version"], "0.0.1");  // it keeps its own
  // an archive from before herdlab recorded provenance
  results["archive"]["experiment"].erase("provenance");
  std::ofstream(dir + "/unknown.json") << results.dump();
  const ProcessResult old = herdlabImport(dir + "/unknown.json", dir + "/c.db");
  ASSERT_EQ(old.exit_code, 0) << old.err;
  EXPECT_NE(old.err.find("does not say which herdlab made it"), std::string::npos) << old.err;
  // a malformed one is refused, naming the field
  results["archive"]["experiment"]["provenance"] = "yesterday";
  std::ofstream(dir + "/bad.json") << results.dump();
  const ProcessResult bad = herdlabImport(dir + "/bad.json", dir + "/d.db");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("/archive/experiment/provenance"), std::string::npos) << bad.err;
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

TEST(RunCli, RefusesToRunAnExperimentAnotherProcessIsRunning) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "s.json", {{"kind", "speed"}, {"params", {{"controllers", {"A+P"}}, {"active_speeds", {1}}, {"trials", 100}, {"duration", 200}}}});
  const std::string db = dir + "/h.db";
  // the first run is still busy (at least one commit in, far from done) when the second starts
  std::optional<ProcessResult> second;
  const ProcessResult first = runProcessKilledWhen({HERDLAB_BIN, "run", spec, "--db", db}, [&] {
    if (second || committedTrials(db) < 1) return false;
    second = herdlabRun({spec, "--db", db});
    return true;
  });
  ASSERT_TRUE(second);
  EXPECT_EQ(first.exit_code, 128 + 9) << "the first run finished before the second started";
  EXPECT_EQ(second->exit_code, 1) << second->err;
  EXPECT_NE(second->err.find("experiment 1 is being run by another process"), std::string::npos) << second->err;
  // once it is gone, the experiment resumes
  const ProcessResult third = herdlabRun({spec, "--db", db, "--threads", "2"});
  EXPECT_EQ(third.exit_code, 0) << third.err;
  EXPECT_NE(third.err.find("resuming experiment 1"), std::string::npos);
}

TEST(RunCli, ResumeFinishesAStoredExperimentWithoutItsSpecFile) {
  const std::string dir = makeTempDir();
  const json spec_json = {{"kind", "ratio"}, {"seed", 9}, {"params", {{"controllers", {"P"}}, {"active_counts", {0, 10}}, {"trials", 60}, {"duration", 300}}}};
  const std::string spec = writeSpec(dir, "s.json", spec_json);
  ASSERT_EQ(herdlabRun({spec, "--db", dir + "/ref.db", "--csv", dir + "/ref"}).exit_code, 0);
  const std::string db = dir + "/h.db";
  const ProcessResult killed = runProcessKilledWhen({HERDLAB_BIN, "run", spec, "--db", db}, [&] { return committedTrials(db) >= 1; });
  ASSERT_EQ(killed.exit_code, 128 + 9);
  fs::remove(spec);
  const ProcessResult r = runProcess({HERDLAB_BIN, "resume", "1", "--db", db, "--csv", dir + "/resumed"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("herdlab resume: resuming experiment 1"), std::string::npos) << r.err;
  for (const std::string f : {"trials.csv", "cells.csv"}) EXPECT_EQ(readFile(dir + "/ref/" + f), readFile(dir + "/resumed/" + f)) << f;
  // bad ids and databases: exit 2, nothing written
  const ProcessResult none = runProcess({HERDLAB_BIN, "resume", "9", "--db", db});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("no experiment 9 in"), std::string::npos) << none.err;
  const ProcessResult zero = runProcess({HERDLAB_BIN, "resume", "0", "--db", db});
  EXPECT_EQ(zero.exit_code, 2);
  EXPECT_NE(zero.err.find("id: must be a whole number from 1 to"), std::string::npos) << zero.err;
  EXPECT_EQ(runProcess({HERDLAB_BIN, "resume", "abc", "--db", db}).exit_code, 2);
  EXPECT_EQ(runProcess({HERDLAB_BIN, "resume", "1", "--db", dir + "/missing.db"}).exit_code, 2);
  EXPECT_FALSE(fs::exists(dir + "/missing.db"));
}

// stderr into a file (a Slurm log): plain lines, one whenever another 5 % is done (or
// every 30 s), each with the counts, what is committed, throughput and ETA
TEST(RunCli, ALogGetsAPlainProgressLineEveryFivePercent) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "s.json", {{"kind", "evaluation"}, {"seed", 4},
                                                     {"params", {{"trials", 400}, {"duration", 100}}}});
  const ProcessResult r = herdlabRun({spec, "--db", dir + "/h.db", "--threads", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos);
  EXPECT_EQ(r.err.find("\x1b["), std::string::npos);
  const std::regex line_re(R"(^herdlab run: (\d+)% (\d+)/400 trials, (\d+) committed, [0-9.e+-]+ trials/s, elapsed \S+, ETA \S+$)");
  std::istringstream in(r.err);
  std::string text;
  std::vector<int> percents;
  std::vector<std::pair<long, long>> counts;  // done, committed
  while (std::getline(in, text)) {
    std::smatch m;
    if (!std::regex_search(text, m, std::regex("trials/s"))) continue;
    ASSERT_TRUE(std::regex_match(text, m, line_re)) << text;
    percents.push_back(std::stoi(m[1]));
    counts.emplace_back(std::stol(m[2]), std::stol(m[3]));
    EXPECT_LE(std::stol(m[3]), std::stol(m[2])) << text;  // committed never ahead of done
  }
  ASSERT_FALSE(percents.empty()) << r.err;
  EXPECT_EQ(percents.back(), 100) << r.err;
  EXPECT_TRUE(std::is_sorted(percents.begin(), percents.end())) << r.err;
  // lines while it ran, not only the last, and none twice in one 5 % step (the last line,
  // written at the end, may share the step of the one before)
  EXPECT_GE(percents.size(), 4u) << r.err;
  for (std::size_t i = 1; i + 1 < percents.size(); ++i) EXPECT_NE(percents[i] / 5, percents[i - 1] / 5) << r.err;
  // no counts twice: the line written at the end is not written again by the loop (two
  // 100 % lines may differ in what was committed: the commits come by event)
  const std::set<std::pair<long, long>> distinct(counts.begin(), counts.end());
  EXPECT_EQ(distinct.size(), counts.size()) << r.err;
}

// an experiment done before the progress line starts is counted once: trials done never
// exceed the total (it read "200% 2/1 trials")
TEST(RunCli, AShortRunsProgressNeverCountsATrialTwice) {
  const std::string dir = makeTempDir();
  for (int trials : {1, 2}) {
    const std::string spec = writeSpec(dir, "s.json", {{"kind", "evaluation"}, {"seed", trials}, {"params", {{"trials", trials}, {"duration", 1}}}});
    const ProcessResult r = herdlabRun({spec, "--db", dir + "/h.db"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::regex line_re(R"(herdlab run: (\d+)% (\d+)/(\d+) trials, (\d+) committed)");
    int lines = 0;
    std::set<std::string> counts;  // no line says the same counts twice
    for (std::sregex_iterator it(r.err.begin(), r.err.end(), line_re), end; it != end; ++it, ++lines) {
      EXPECT_LE(std::stoi((*it)[1]), 100) << r.err;
      EXPECT_LE(std::stol((*it)[2]), std::stol((*it)[3])) << r.err;
      EXPECT_TRUE(counts.insert((*it)[2].str() + "," + (*it)[4].str()).second) << r.err;
    }
    EXPECT_GE(lines, 1) << r.err;
    EXPECT_NE(r.err.find("100% " + std::to_string(trials) + "/" + std::to_string(trials) + " trials"), std::string::npos) << r.err;
  }
}

// docs/herdlab.sbatch's recipe: a VACUUM INTO snapshot taken while herdlab run writes is a
// consistent database, and a run resumed from it ends as an uninterrupted one.
TEST(RunCli, ASnapshotTakenWhileRunningResumesToTheSameCsv) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "s.json", {{"kind", "ratio"}, {"seed", 12}, {"params", {{"controllers", {"A+P"}}, {"active_counts", {0, 5, 10}}, {"trials", 40}, {"duration", 300}}}});
  ASSERT_EQ(herdlabRun({spec, "--db", dir + "/ref.db", "--csv", dir + "/ref"}).exit_code, 0);
  const std::string live = dir + "/live.db", snap = dir + "/snap.db";
  std::optional<ProcessResult> vacuum;
  const ProcessResult killed = runProcessKilledWhen({HERDLAB_BIN, "run", spec, "--db", live}, [&] {
    if (committedTrials(live) < 1) return false;
    vacuum = runProcess({"/usr/bin/sqlite3", live, "VACUUM INTO '" + snap + "'"});
    return true;  // then the job dies
  });
  ASSERT_TRUE(vacuum);
  ASSERT_EQ(killed.exit_code, 128 + 9) << "it finished before the snapshot";
  ASSERT_EQ(vacuum->exit_code, 0) << vacuum->err;
  EXPECT_EQ(runProcess({"/usr/bin/sqlite3", snap, "PRAGMA integrity_check"}).out, "ok\n");
  const ProcessResult resumed = herdlabRun({spec, "--db", snap, "--csv", dir + "/snap"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resuming experiment 1"), std::string::npos) << resumed.err;
  for (const std::string f : {"trials.csv", "cells.csv"}) EXPECT_EQ(readFile(dir + "/ref/" + f), readFile(dir + "/snap/" + f)) << f;
}

// Kills `herdlab run` with SIGKILL at `kills` random points (random numbers of committed
// trials, then a random 0-50 ms more, so a kill may land inside a transaction or a
// trial), then lets it finish; compares every CSV with an uninterrupted run's and checks
// that the last run recomputed nothing that was committed.
// `launcher` (e.g. mpirun -np 2) runs the killed runs and the last one; the reference is
// always one plain process.
void crashAndCompare(const json& spec_json, const std::vector<std::string>& files, int kills, long total,
                     const std::vector<std::string>& launcher = {}) {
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
    std::vector<std::string> argv = launcher;
    argv.insert(argv.end(), {HERDLAB_BIN, "run", spec, "--db", db, "--csv", dir + "/crash"});
    const ProcessResult r = runProcessKilledWhen(argv, [&] {
      if (!reached && committedTrials(db) >= threshold) reached = std::chrono::steady_clock::now();
      return reached && std::chrono::steady_clock::now() - *reached >= std::chrono::milliseconds(extra_ms);
    });
    // a kill that lands after the last trial was committed (a slow poll on a loaded
    // machine) interrupted nothing: it counts as a run that finished first
    const bool mid_run = r.exit_code == 128 + 9 && committedTrials(db) < total;
    if (mid_run) ++killed;
    points += ' ';
    points += std::to_string(threshold);
    if (!mid_run) points += " (finished first)";
  }
  EXPECT_GE(killed, kills - 1) << "runs finished before they were killed: the experiment is too small";
  std::vector<std::string> argv = launcher;
  argv.insert(argv.end(), {HERDLAB_BIN, "run", spec, "--db", dir + "/crash.db", "--csv", dir + "/crash"});
  const ProcessResult last = runProcess(argv);
  ASSERT_EQ(last.exit_code, 0) << last.err;
  // "resuming experiment 1: N of M trials committed", or, if the last killed run had
  // committed everything, "is done already"
  const bool done_already = last.err.find("(same spec) is done already") != std::string::npos;
  const long committed = done_already ? total : parseLong(last.err, "(\\d+) of \\d+ trials committed");
  const long logged_total = done_already ? total : parseLong(last.err, "\\d+ of (\\d+) trials committed");
  const long ran = parseLong(last.err, "ran (\\d+) trials");
  EXPECT_GE(committed, thresholds.back()) << last.err;
  EXPECT_EQ(ran, logged_total - committed) << last.err;  // nothing committed was run again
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

#ifdef HERDLAB_MPIRUN
// ---- under MPI: the same bytes as one process ----

std::vector<std::string> mpirun(int ranks) {
  return {HERDLAB_MPIRUN, "-np", std::to_string(ranks), "--oversubscribe", "--allow-run-as-root"};
}

ProcessResult herdlabMpiRun(int ranks, std::vector<std::string> args) {
  std::vector<std::string> argv = mpirun(ranks);
  argv.insert(argv.end(), {HERDLAB_BIN, "run"});
  argv.insert(argv.end(), args.begin(), args.end());
  return runProcess(argv);
}

// trials run by each rank, from "trials by rank: 12 30"
std::vector<long> trialsByRank(const std::string& err) {
  std::smatch m;
  std::vector<long> out;
  if (!std::regex_search(err, m, std::regex("trials by rank:([ 0-9]+)"))) return out;
  std::istringstream in(m[1].str());
  for (long n; in >> n;) out.push_back(n);
  return out;
}

// Runs `spec` in one process (2 threads) and on 2 MPI ranks (1 thread each), each into a
// fresh database, and compares the CSV files and the JSON results byte for byte.
void mpiMatchesOneProcess(const json& spec_json, const std::vector<std::string>& files) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "spec.json", spec_json);
  const ProcessResult one = herdlabRun({spec, "--db", dir + "/one.db", "--csv", dir + "/one"});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const ProcessResult two = herdlabMpiRun(2, {spec, "--db", dir + "/two.db", "--csv", dir + "/two"});
  ASSERT_EQ(two.exit_code, 0) << two.err;
  EXPECT_NE(two.err.find("MPI, 2 ranks, 2 worker threads"), std::string::npos) << two.err;
  for (const std::string& f : files) {
    const std::string a = readFile(dir + "/one/" + f), b = readFile(dir + "/two/" + f);
    EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 2) << f;
    EXPECT_EQ(a, b) << f << " differs between one process and 2 MPI ranks";
  }
  json a = json::parse(one.out), b = json::parse(two.out);
  for (json* r : {&a, &b}) (*r).erase("experiment");  // timestamps and the estimate
  EXPECT_EQ(a.dump(), b.dump());
  // both ranks ran trials, and together all of them
  const std::vector<long> by_rank = trialsByRank(two.err);
  ASSERT_EQ(by_rank.size(), 2u) << two.err;
  EXPECT_GT(by_rank[0], 0);
  EXPECT_GT(by_rank[1], 0);
  EXPECT_EQ(by_rank[0] + by_rank[1], parseLong(two.err, "ran (\\d+) trials"));
}

TEST(RunCliMpi, SweepOfUnequalTrialsMatchesOneProcess) {
  // trials of 4 + 8 bodies and of 12 + 60: the ranks must share them as they come
  mpiMatchesOneProcess({{"kind", "generalization"}, {"seed", 3},
                        {"params", {{"controllers", {"A+P"}}, {"scenarios", {"combined"}}, {"shepherds", {4, 12}},
                                    {"elements", {8, 60}}, {"trials", 6}, {"duration", 40}}}},
                       {"trials.csv", "cells.csv"});
}

TEST(RunCliMpi, EvolutionMatchesOneProcess) {
  mpiMatchesOneProcess({{"kind", "evolution"}, {"seed", 4},
                        {"params", {{"generations", 4}, {"population", 6}, {"trials", 2}, {"duration", 40}, {"runs", 2},
                                    {"post_evaluations", 6}}}},
                       {"trials.csv", "generations.csv"});
}

TEST(RunCliMpi, KilledJobResumesFromTheLastCommit) {
  crashAndCompare({{"kind", "sweep"}, {"seed", 6},
                   {"params", {{"controllers", {"A+P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}},
                               {"trials", 60}, {"duration", 300}}}},
                  {"trials.csv", "cells.csv"}, 2, 120, mpirun(2));
}

TEST(RunCliMpi, InvalidSpecFailsOnEveryRankWithItsProblems) {
  const std::string dir = makeTempDir();
  const std::string spec = writeSpec(dir, "bad.json", {{"kind", "ratio"}, {"params", {{"trials", -1}}}});
  const ProcessResult r = herdlabMpiRun(2, {spec, "--db", dir + "/x.db"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("/params/trials"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/x.db"));
}
#endif

}  // namespace
}  // namespace herdlab::testing
