// Experiments stored by an older herdlab keep the world they resolved: a database made by
// herdlab 0.1.0 (tests/fixtures/db-0.1.0, the random walk's default then 1 cm/s) resumes
// and exports in that world, byte for byte, and its archive imports the same; and one made
// by the last build with the friction joint (tests/fixtures/db-11ee12a) does the same.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <map>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "run_process.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const std::string kFixture = HERDLAB_FIXTURES "/db-0.1.0";
const std::string kJointFixture = HERDLAB_FIXTURES "/db-11ee12a";  // see its tests below

ProcessResult herdlab(std::vector<std::string> args) {
  args.insert(args.begin(), HERDLAB_BIN);
  return runProcess(args);
}

// A copy of a fixture's stored database in a fresh directory.
std::string copyOfStoredDb(const std::string& fixture = kFixture) {
  const std::string dir = makeTempDir();
  fs::copy_file(fixture + "/stored.db", dir + "/stored.db");
  return dir;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// a trials.csv row without its first column (the experiment's id in its own database)
std::string withoutId(const std::string& row) { return row.substr(row.find(',')); }

// A CSV without quoted fields as column name -> its values, row by row.
std::map<std::string, std::vector<std::string>> columns(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  for (const std::string& l : lines(text)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream in(l + ",");
    while (std::getline(in, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  std::map<std::string, std::vector<std::string>> out;
  for (std::size_t c = 0; !rows.empty() && c < rows[0].size(); ++c)
    for (std::size_t r = 1; r < rows.size(); ++r) out[rows[0][c]].push_back(c < rows[r].size() ? rows[r][c] : "");
  return out;
}

double walkOf(const json& results) { return results["spec"]["world"]["active"]["wheel_noise_std"].get<double>(); }

TEST(StoredWorld, AFinishedExperimentExportsTheSameBytes) {
  const std::string dir = copyOfStoredDb();
  const ProcessResult r = herdlab({"resume", "1", "--db", dir + "/stored.db", "--csv", dir + "/eval"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(readFile(dir + "/eval/trials.csv"), readFile(kFixture + "/eval/trials.csv"));
  EXPECT_EQ(readFile(dir + "/eval/cells.csv"), readFile(kFixture + "/eval/cells.csv"));
  EXPECT_EQ(walkOf(json::parse(r.out)), 1.0);

  const ProcessResult e = herdlab({"resume", "2", "--db", dir + "/stored.db", "--csv", dir + "/evo"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(readFile(dir + "/evo/trials.csv"), readFile(kFixture + "/evo/trials.csv"));
  // generations.csv has named its columns since schema 6: the old ones hold the same
  // bytes, and what the old build did not store is empty
  auto now = columns(readFile(dir + "/evo/generations.csv"));
  auto then = columns(readFile(kFixture + "/evo/generations.csv"));
  ASSERT_EQ(then["generation"].size(), 3u);
  const std::map<std::string, std::string> renamed = {{"best", "generation_best"}, {"median", "generation_median"},
                                                      {"mean", "generation_mean"}};
  for (const auto& [old_name, values] : then) {
    std::string name = old_name;
    if (renamed.count(old_name)) name = renamed.at(old_name);
    if (old_name.size() == 2 && old_name[0] == 'v') name = "best_so_far_" + old_name;
    EXPECT_EQ(now[name], values) << old_name << " -> " << name;
  }
  for (const char* empty : {"mean_v0", "mean_eval_trials", "mean_eval_fitness"})
    EXPECT_EQ(now[empty], std::vector<std::string>(3, "")) << empty;
  EXPECT_EQ(walkOf(json::parse(e.out)), 1.0);
}

// The interrupted experiment finishes in its stored world: the trials committed before
// stay as they were, and every other trial is what this build computes for that world
// (1 cm/s), not for the new default (12.8 cm/s).
TEST(StoredWorld, AnInterruptedExperimentResumesInItsStoredWorld) {
  const std::string dir = copyOfStoredDb();
  const ProcessResult r = herdlab({"resume", "3", "--db", dir + "/stored.db", "--csv", dir + "/resumed"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json results = json::parse(r.out);
  EXPECT_EQ(walkOf(results), 1.0);
  EXPECT_EQ(results["experiment"]["status"], "done");

  // the same resolved spec, run from nothing by this build
  std::ofstream(dir + "/resolved.json") << results["spec"].dump();
  const ProcessResult fresh = herdlab({"run", dir + "/resolved.json", "--db", dir + "/fresh.db", "--csv", dir + "/fresh"});
  ASSERT_EQ(fresh.exit_code, 0) << fresh.err;
  // and the same spec in the new default world
  json now = results["spec"];
  now["world"]["active"]["wheel_noise_std"] = 12.8;
  std::ofstream(dir + "/now.json") << now.dump();
  const ProcessResult other = herdlab({"run", dir + "/now.json", "--db", dir + "/now.db", "--csv", dir + "/now"});
  ASSERT_EQ(other.exit_code, 0) << other.err;

  // the trials (cell, trial) that herdlab 0.1.0 committed before it was killed
  std::set<std::string> committed;
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2((kFixture + "/stored.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT cell, trial FROM trials WHERE experiment_id = 3", -1, &st, nullptr), SQLITE_OK);
    while (sqlite3_step(st) == SQLITE_ROW)
      committed.insert(std::to_string(sqlite3_column_int(st, 0)) + "," + std::to_string(sqlite3_column_int(st, 1)));
    sqlite3_finalize(st);
    sqlite3_close(db);
  }
  ASSERT_EQ(committed.size(), 7u);

  const auto resumed = lines(readFile(dir + "/resumed/trials.csv"));
  const auto same = lines(readFile(dir + "/fresh/trials.csv"));
  const auto changed = lines(readFile(dir + "/now/trials.csv"));
  ASSERT_EQ(resumed.size(), 49u);  // header + 2 cells x 24 trials
  ASSERT_EQ(same.size(), resumed.size());
  ASSERT_EQ(changed.size(), resumed.size());
  EXPECT_EQ(resumed[0], same[0]);
  // columns: experiment_id, kind, cell, controller, scenario, m, n_a, n_p, active_speed, trial, seed, ...
  int compared = 0, differ_in_new_world = 0;
  for (std::size_t i = 1; i < resumed.size(); ++i) {
    std::vector<std::string> cols;
    std::istringstream row(resumed[i]);
    for (std::string c; std::getline(row, c, ',');) cols.push_back(c);
    ASSERT_GE(cols.size(), 11u) << resumed[i];
    if (committed.count(cols[2] + "," + cols[9])) continue;
    EXPECT_EQ(withoutId(resumed[i]), withoutId(same[i])) << "row " << i;
    differ_in_new_world += withoutId(resumed[i]) != withoutId(changed[i]);
    ++compared;
  }
  EXPECT_EQ(compared, 41);
  EXPECT_GT(differ_in_new_world, 35);  // the test can tell the two worlds apart
}

TEST(StoredWorld, AnOlderArchiveImportsWithItsWorld) {
  const std::string dir = makeTempDir();
  const ProcessResult r = herdlab({"import", kFixture + "/eval/results.json", "--db", dir + "/h.db"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("does not say which herdlab made it"), std::string::npos) << r.err;
  const ProcessResult e = herdlab({"resume", "1", "--db", dir + "/h.db", "--csv", dir + "/eval"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(readFile(dir + "/eval/trials.csv"), readFile(kFixture + "/eval/trials.csv"));
  EXPECT_EQ(readFile(dir + "/eval/cells.csv"), readFile(kFixture + "/eval/cells.csv"));
  EXPECT_EQ(walkOf(json::parse(e.out)), 1.0);
  const ProcessResult evo = herdlab({"import", kFixture + "/evo/results.json", "--db", dir + "/h.db"});
  ASSERT_EQ(evo.exit_code, 0) << evo.err;
}

// The same spec file run again is a new experiment in the new default world; the stored
// one stays as it was, and herdlab run says so.
TEST(StoredWorld, TheSameSpecFileNowResolvesTheNewDefault) {
  const std::string dir = copyOfStoredDb();
  const ProcessResult r = herdlab({"run", kFixture + "/eval.json", "--db", dir + "/stored.db"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json results = json::parse(r.out);
  EXPECT_EQ(results["experiment"]["id"], 4);
  EXPECT_EQ(walkOf(results), 12.8);
  EXPECT_NE(r.err.find("experiment 1 was submitted with this same spec but resolved under older defaults"), std::string::npos)
      << r.err;
  // with the old world written out, it is experiment 1 again (done: its results)
  json spec = json::parse(readFile(kFixture + "/eval.json"));
  spec["world"] = {{"active", {{"wheel_noise_std", 1}}}};
  std::ofstream(dir + "/explicit.json") << spec.dump();
  const ProcessResult again = herdlab({"run", dir + "/explicit.json", "--db", dir + "/stored.db", "--csv", dir + "/again"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["experiment"]["id"], 1);
  EXPECT_EQ(readFile(dir + "/again/trials.csv"), readFile(kFixture + "/eval/trials.csv"));
}

// A database of the last build whose passive friction was a Box2D friction joint (commit
// 11ee12a, tests/fixtures/db-11ee12a): contacts have changed since (docs/model.md §10),
// the stored experiments have not. A finished one exports and imports the same bytes in
// its world; the interrupted friction sweep keeps its 13 committed trials as they were and
// finishes the others in its stored worlds (passive.mu 2.5 and 25), as this build
// computes them; the same spec file is still the same experiment.

double frictionOf(const json& results) { return results["spec"]["world"]["passive"]["mu"].get<double>(); }

TEST(StoredWorld, AFrictionJointExperimentExportsAndImportsTheSameBytes) {
  const std::string dir = copyOfStoredDb(kJointFixture);
  const ProcessResult r = herdlab({"resume", "1", "--db", dir + "/stored.db", "--csv", dir + "/eval"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(readFile(dir + "/eval/trials.csv"), readFile(kJointFixture + "/eval/trials.csv"));
  EXPECT_EQ(readFile(dir + "/eval/cells.csv"), readFile(kJointFixture + "/eval/cells.csv"));
  EXPECT_EQ(frictionOf(json::parse(r.out)), 2.5);
  EXPECT_EQ(json::parse(r.out)["provenance"]["git_commit"].get<std::string>().substr(0, 7), "11ee12a") << r.out.substr(0, 400);

  const ProcessResult i = herdlab({"import", kJointFixture + "/eval/results.json", "--db", dir + "/imported.db"});
  ASSERT_EQ(i.exit_code, 0) << i.err;
  const ProcessResult e = herdlab({"resume", "1", "--db", dir + "/imported.db", "--csv", dir + "/imported"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(readFile(dir + "/imported/trials.csv"), readFile(kJointFixture + "/eval/trials.csv"));
  EXPECT_EQ(readFile(dir + "/imported/cells.csv"), readFile(kJointFixture + "/eval/cells.csv"));

  // the same spec file resolves the same world, so it is experiment 1 again, done
  const ProcessResult again = herdlab({"run", kJointFixture + "/eval.json", "--db", dir + "/stored.db", "--csv", dir + "/again"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["experiment"]["id"], 1);
  EXPECT_EQ(readFile(dir + "/again/trials.csv"), readFile(kJointFixture + "/eval/trials.csv"));
}

TEST(StoredWorld, AnInterruptedFrictionSweepFinishesInItsStoredWorlds) {
  const std::string dir = copyOfStoredDb(kJointFixture);
  // resumed by this build
  const ProcessResult resumed_run = herdlab({"resume", "2", "--db", dir + "/stored.db", "--csv", dir + "/resumed", "--threads", "1"});
  ASSERT_EQ(resumed_run.exit_code, 0) << resumed_run.err;
  const json results = json::parse(resumed_run.out);
  EXPECT_EQ(results["experiment"]["status"], "done");
  EXPECT_EQ(results["spec"]["params"]["parameters"]["passive.mu"], json::parse("[2.5, 25.0]"));

  std::map<std::string, std::string> committed;  // "cell,trial" -> outcome columns
  {
    sqlite3* db = nullptr;
    // (a copy: SQLite opens even a read-only WAL database with files beside it)
    fs::copy_file(kJointFixture + "/stored.db", dir + "/committed.db");
    ASSERT_EQ(sqlite3_open_v2((dir + "/committed.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT cell, trial, success FROM trials WHERE experiment_id = 2", -1, &st, nullptr),
              SQLITE_OK);
    while (sqlite3_step(st) == SQLITE_ROW)
      committed[std::to_string(sqlite3_column_int(st, 0)) + "," + std::to_string(sqlite3_column_int(st, 1))] =
          std::to_string(sqlite3_column_double(st, 2));
    sqlite3_finalize(st);
    sqlite3_close(db);
  }
  ASSERT_EQ(committed.size(), 13u);

  // the same resolved spec run from nothing by this build
  std::ofstream(dir + "/resolved.json") << results["spec"].dump();
  const ProcessResult fresh = herdlab({"run", dir + "/resolved.json", "--db", dir + "/fresh.db", "--csv", dir + "/fresh"});
  ASSERT_EQ(fresh.exit_code, 0) << fresh.err;
  const auto resumed = columns(readFile(dir + "/resumed/trials.csv"));
  const auto same = columns(readFile(dir + "/fresh/trials.csv"));
  ASSERT_EQ(resumed.at("trial").size(), 48u);
  ASSERT_EQ(same.at("trial").size(), 48u);
  int kept = 0, recomputed = 0, differ = 0;
  for (std::size_t k = 0; k < 48; ++k) {
    const std::string key = resumed.at("cell")[k] + "," + resumed.at("trial")[k];
    EXPECT_EQ(resumed.at("passive.mu")[k], same.at("passive.mu")[k]);
    if (committed.count(key)) {
      // as the old build stored it
      EXPECT_EQ(std::to_string(std::stod(resumed.at("success")[k])), committed.at(key)) << key;
      ++kept;
      differ += resumed.at("fitness")[k] != same.at("fitness")[k];
    } else {
      EXPECT_EQ(resumed.at("fitness")[k], same.at("fitness")[k]) << key;
      EXPECT_EQ(resumed.at("success")[k], same.at("success")[k]) << key;
      ++recomputed;
    }
  }
  EXPECT_EQ(kept, 13);
  EXPECT_EQ(recomputed, 35);
  EXPECT_GT(differ, 0);  // the contacts did change: the test can tell the two builds apart
}

}  // namespace
}  // namespace herdlab::testing
