// Ids that are never given twice, a busy database that delays
// but never fails, POST /experiments/{id}/resume, and taking over what a killed
// `herdlab run` left. Every resumed experiment ends with the bytes of an uninterrupted one.
#include <sqlite3.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <thread>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

struct Csvs {
  std::string trials, other;  // other: cells.csv, or generations.csv of an evolution
};

Csvs csvsOf(unsigned short port, long id, bool evolution) {
  const std::string base = "/experiments/" + std::to_string(id);
  return {httpGet(port, base + "/trials.csv").body, httpGet(port, base + (evolution ? "/generations.csv" : "/cells.csv")).body};
}

// The CSV files of `spec` run from start to end, undisturbed, as experiment 1.
Csvs reference(const json& spec) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = submit(server.port(), spec);
  EXPECT_NE(waitForEnd(server.port(), id).find("\"status\":\"done\""), std::string::npos);
  return csvsOf(server.port(), id, spec["kind"] == "evolution");
}

std::string status(unsigned short port, long id) { return body(httpGet(port, "/experiments/" + std::to_string(id)))["status"]; }
long done(unsigned short port, long id) { return body(httpGet(port, "/experiments/" + std::to_string(id)))["progress"]["done"]; }

const json kSweep = {{"kind", "sweep"}, {"seed", 3},
                     {"params", {{"controllers", {"A+P", "P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}}, {"trials", 40}, {"duration", 100}}}};
const json kEvolution = {{"kind", "evolution"}, {"seed", 3},
                         {"params", {{"generations", 6}, {"population", 4}, {"trials", 2}, {"duration", 100}, {"runs", 2}, {"post_evaluations", 4}}}};

// Deleting the newest experiment gave its id to the next one.
// A resume and a delete of the same stopped experiment at the same instant: one wins,
// the other is refused, and no job runs on an experiment that is gone.
TEST(Recovery, AResumeAndADeleteAtOnceOneWins) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--workers", "1"});
  const unsigned short port = server.port();
  for (int round = 0; round < 15; ++round) {
    const long id = submit(port, longSpec());
    ASSERT_EQ(httpChange(port, "POST", "/experiments/" + std::to_string(id) + "/cancel").status, 202);
    ASSERT_TRUE(waitFor([&] { return status(port, id) == "cancelled"; }));
    const std::string base = "/experiments/" + std::to_string(id);
    int resumed = 0, deleted = 0;
    std::thread resume([&] { resumed = httpChange(port, "POST", base + "/resume").status; });
    std::thread del([&] { deleted = httpChange(port, "DELETE", base).status; });
    resume.join();
    del.join();
    if (resumed == 202) {
      EXPECT_EQ(deleted, 409) << round;
      EXPECT_EQ(httpChange(port, "POST", base + "/cancel").status, 202) << round;  // it runs: stop it
      ASSERT_TRUE(waitFor([&] { return status(port, id) == "cancelled"; }));
    } else {
      EXPECT_EQ(deleted, 204) << round;
      EXPECT_EQ(resumed, 404) << round;  // it is gone
      EXPECT_EQ(httpGet(port, base).status, 404);
    }
  }
  EXPECT_EQ(server.log().find("FOREIGN KEY"), std::string::npos) << server.log();
  // (the status is stored a moment before the job counts as ended: read until it does)
  EXPECT_TRUE(waitFor([&] { return metric(port, "herdlab_running_experiments") == 0; }, std::chrono::seconds(5)));
}

TEST(Recovery, IdsAreNeverGivenTwice) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const json tiny = {{"kind", "evaluation"}, {"params", {{"trials", 1}, {"duration", 5}}}};
  const long a = submit(server.port(), tiny), b = submit(server.port(), tiny);
  waitForEnd(server.port(), b);
  ASSERT_EQ(httpChange(server.port(), "DELETE", "/experiments/" + std::to_string(b)).status, 204);
  const long c = submit(server.port(), tiny);
  EXPECT_EQ(c, b + 1);
  EXPECT_GT(c, a);
  EXPECT_EQ(httpGet(server.port(), "/experiments/" + std::to_string(b)).status, 404);  // an old link names nothing else
}

// Another process holding a write lock for more than 5 s (BEGIN EXCLUSIVE in the
// sqlite3 shell) failed a running experiment for good, and a POST got 500 with SQL text.
TEST(Recovery, ABusyDatabaseDelaysButFailsNothing) {
  const Csvs expected = reference(kSweep);
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long id = submit(port, kSweep);
  ASSERT_TRUE(waitFor([&] { return done(port, id) > 0; }));
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(f.db.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  const auto locked = std::chrono::steady_clock::now();
  // a change meanwhile: 503 with Retry-After, and nothing of SQL or paths in it
  const HttpReply post = httpPostJson(port, "/experiments", R"({"kind":"evaluation","params":{"trials":1,"duration":5}})");
  EXPECT_EQ(post.status, 503) << post.body;
  EXPECT_EQ(post.header("retry-after"), "2");
  for (const std::string& leak : std::vector<std::string>{"SQL", "BEGIN", "database is locked", f.db, f.dir}) EXPECT_EQ(post.body.find(leak), std::string::npos) << post.body;
  EXPECT_EQ(httpGet(port, "/experiments/" + std::to_string(id)).status, 200);  // reads go on
  // held for longer than SQLite's old 5 s busy timeout
  std::this_thread::sleep_until(locked + std::chrono::milliseconds(6500));
  EXPECT_EQ(status(port, id), "running");
  ASSERT_EQ(sqlite3_exec(other, "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(other);
  EXPECT_NE(waitForEnd(port, id).find("\"status\":\"done\""), std::string::npos);
  const Csvs got = csvsOf(port, id, false);
  EXPECT_EQ(got.trials, expected.trials);
  EXPECT_EQ(got.other, expected.other);
  EXPECT_NE(server.log().find("locked by another process"), std::string::npos) << server.log();
}

// POST /experiments/{id}/resume: a cancelled (or failed) experiment goes on from what was
// committed, to the same bytes as a run that was never stopped.
TEST(Recovery, ResumeGoesOnFromWhatWasCommittedToTheSameBytes) {
  for (const json& spec : {kSweep, kEvolution}) {
    const bool evolution = spec["kind"] == "evolution";
    const Csvs expected = reference(spec);
    Fixture f;
    ServerProcess server(f.db, f.web);
    const unsigned short port = server.port();
    const long id = submit(port, spec);
    const std::string self = "/experiments/" + std::to_string(id);
    EXPECT_EQ(httpChange(port, "POST", self + "/resume").status, 409);  // running already
    // stopped part-way (after a commit, or a generation)
    ASSERT_TRUE(waitFor([&] { return done(port, id) >= (evolution ? 8 : 32); }));
    ASSERT_EQ(httpChange(port, "POST", self + "/cancel", "{}").status, 202);
    EXPECT_NE(waitForEnd(port, id).find("\"status\":\"cancelled\""), std::string::npos);
    const long stopped_at = done(port, id);
    ASSERT_LT(stopped_at, body(httpGet(port, self))["progress"]["total"].get<long>()) << "it finished before the cancel";
    const HttpReply resumed = httpChange(port, "POST", self + "/resume");
    ASSERT_EQ(resumed.status, 202) << resumed.body;
    EXPECT_EQ(body(resumed)["progress"]["done"], stopped_at);
    EXPECT_NE(waitForEnd(port, id).find("\"status\":\"done\""), std::string::npos);
    const Csvs got = csvsOf(port, id, evolution);
    EXPECT_EQ(got.trials, expected.trials) << spec["kind"];
    EXPECT_EQ(got.other, expected.other) << spec["kind"];
    EXPECT_EQ(httpChange(port, "POST", self + "/resume").status, 409);  // done: nothing to resume
    EXPECT_EQ(httpChange(port, "POST", "/experiments/999/resume").status, 404);
  }
}

// What a killed `herdlab run` leaves "running" (its lock gone with it): the next
// `herdlab serve` takes it over at start and finishes it.
TEST(Recovery, ServeTakesOverWhatAKilledRunLeft) {
  const Csvs expected = reference(kSweep);
  Fixture f;
  std::ofstream(f.dir + "/s.json") << kSweep.dump();
  const ProcessResult killed = runProcessKilledWhen({HERDLAB_BIN, "run", f.dir + "/s.json", "--db", f.db}, [&] {
    sqlite3* db = nullptr;
    long n = 0;
    if (sqlite3_open_v2(f.db.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
      sqlite3_stmt* s = nullptr;
      if (sqlite3_prepare_v2(db, "SELECT trials_done FROM experiments WHERE id = 1", -1, &s, nullptr) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
        n = sqlite3_column_int64(s, 0);
      sqlite3_finalize(s);
    }
    sqlite3_close(db);
    return n > 0;
  });
  ASSERT_EQ(killed.exit_code, 128 + 9) << "it finished before it was killed";
  ServerProcess server(f.db, f.web);
  EXPECT_NE(server.log().find("1 experiment resumed"), std::string::npos) << server.log();
  EXPECT_NE(waitForEnd(server.port(), 1).find("\"status\":\"done\""), std::string::npos);
  const Csvs got = csvsOf(server.port(), 1, false);
  EXPECT_EQ(got.trials, expected.trials);
  EXPECT_EQ(got.other, expected.other);
}

// A database from a version that let through a goal Box2D cannot hold (1e100 cm) kept an
// experiment that aborted the server on every start: now it fails, named, and the server
// serves the rest.
TEST(Recovery, AStoredSpecThisVersionRefusesFailsAndTheServerGoesOn) {
  Fixture f;
  {
    ServerProcess server(f.db, f.web);
    const long id = submit(server.port(), {{"kind", "evaluation"}, {"params", {{"trials", 1}, {"duration", 5}}}});
    EXPECT_NE(waitForEnd(server.port(), id).find("\"status\":\"done\""), std::string::npos);
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(f.db.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE experiments SET status = 'running', resolved = json_set(resolved, '$.world.goal.x', 1e100) WHERE id = 1",
                         nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  ServerProcess server(f.db, f.web);
  const json stored = body(httpGet(server.port(), "/experiments/1"));
  EXPECT_EQ(stored["status"], "failed");
  EXPECT_NE(stored["error"].get<std::string>().find("/world/goal/x"), std::string::npos) << stored;
  const long next = submit(server.port(), {{"kind", "evaluation"}, {"params", {{"trials", 1}, {"duration", 5}}}});
  EXPECT_NE(waitForEnd(server.port(), next).find("\"status\":\"done\""), std::string::npos);
}

}  // namespace
}  // namespace herdlab::testing
