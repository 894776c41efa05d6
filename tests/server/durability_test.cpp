// A database a researcher can copy, back up and trust: the database file alone holds
// what has ended (checkpoints at an experiment's end, when idle and at close), `herdlab
// backup` makes a one-file copy of a database in use, and a database whose write-ahead
// log is gone (with the data in it) is refused rather than started empty. Also the
// headers every answer carries, and spreadsheet-safe CSV text.
#include <sqlite3.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

// Runs `sql` (one value) on a copy of the database file alone, without its -wal or -shm:
// what a researcher who copies herdlab.db would get. "" if the copy holds no such table.
std::string inFileAlone(const std::string& db, const std::string& sql) {
  const std::string copy = makeTempDir() + "/copy.db";
  std::filesystem::copy_file(db, copy);
  sqlite3* c = nullptr;
  std::string value;
  if (sqlite3_open_v2(copy.c_str(), &c, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(c, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW &&
        sqlite3_column_text(st, 0))
      value = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(c);
  return value;
}

json small(const std::string& name) { return {{"kind", "evaluation"}, {"name", name}, {"params", {{"trials", 2}, {"duration", 20}}}}; }

TEST(Durability, AnEndedExperimentIsInTheDatabaseFileAlone) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--checkpoint-idle", "1"});
  const long id = submit(server.port(), small("kept"));
  ASSERT_NE(waitForEnd(server.port(), id).find("\"status\":\"done\""), std::string::npos);
  const std::string sql = "SELECT status || ' ' || name FROM experiments WHERE id = " + std::to_string(id);
  EXPECT_TRUE(waitFor([&] { return inFileAlone(f.db, sql) == "done kept"; }, std::chrono::seconds(20))) << inFileAlone(f.db, sql);
  // a change that ends no experiment (a new controller) is copied in once the server is
  // idle (--checkpoint-idle: here 1 s without a commit; 10 by default)
  ASSERT_EQ(httpPostJson(server.port(), "/controllers", R"({"name":"mine","values":[0,0.1,0.2,0.3,0.4,0.5,0.6,0.7]})").status, 201);
  EXPECT_TRUE(waitFor([&] { return inFileAlone(f.db, "SELECT name FROM controllers WHERE name = 'mine'") == "mine"; },
                      std::chrono::seconds(30)));
  EXPECT_EQ(server.stop(SIGTERM), 0);
  EXPECT_FALSE(std::filesystem::exists(f.db + "-wal") && std::filesystem::file_size(f.db + "-wal") > 0)
      << "the log is empty after a clean stop";
}

// The status column of an experiment in the database file itself (its log included).
std::string storedStatus(const std::string& db, long id) {
  sqlite3* c = nullptr;
  std::string value;
  if (sqlite3_open_v2(db.c_str(), &c, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    const std::string sql = "SELECT status FROM experiments WHERE id = " + std::to_string(id);
    if (sqlite3_prepare_v2(c, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
      value = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(c);
  return value;
}

// A database that turns read-only under a running experiment (tests/server/readonly_vfs.cpp
// makes every write fail while a file exists, as a file system remounted read-only does):
// the experiment fails, its status is held and shown as it is, the list and /metrics agree,
// a change gets 503 saying why, and once writes go through again the status is stored and
// the experiment resumes from what was committed.
TEST(Durability, AStatusTheDatabaseRefusesIsHeldShownAndStoredLater) {
  Fixture f;
  const std::string flag = makeTempDir() + "/read-only";
  std::string asan = std::getenv("ASAN_OPTIONS") ? std::getenv("ASAN_OPTIONS") : "";
  ServerProcess server(f.db, f.web, {}, "127.0.0.1",
                       {std::string("LD_PRELOAD=") + HERDLAB_TEST_READONLY_VFS, "HERDLAB_TEST_READONLY_FLAG=" + flag,
                        "ASAN_OPTIONS=" + asan + (asan.empty() ? "" : ":") + "verify_asan_link_order=0"});
  const unsigned short port = server.port();
  const long id = submit(port, {{"kind", "evaluation"}, {"name", "on a failing disk"}, {"params", {{"trials", 100000}, {"duration", 30}}}});
  const std::string self = "/experiments/" + std::to_string(id);
  json e;
  ASSERT_TRUE(waitFor([&] {
    e = body(httpGet(port, self));
    return e["progress"]["done"].get<long>() > 0;
  })) << e.dump();
  { std::ofstream(flag) << "writes fail from now on\n"; }

  // its next commit fails, so it fails; that status cannot be stored either
  ASSERT_TRUE(waitFor([&] {
    e = body(httpGet(port, self));
    return e["status"] == "failed";
  })) << e.dump();
  EXPECT_EQ(e["status_stored"], false);
  EXPECT_NE(e["error"].get<std::string>().find("did not take a write"), std::string::npos) << e["error"];
  EXPECT_EQ(storedStatus(f.db, id), "running");  // what the file still says
  // the list (filtered or not) and /metrics say what the experiment says
  const json list = body(httpGet(port, "/experiments"));
  ASSERT_EQ(list["experiments"].size(), 1u);
  EXPECT_EQ(list["experiments"][0]["status"], "failed");
  EXPECT_EQ(body(httpGet(port, "/experiments?status=running"))["total"], 0);
  EXPECT_EQ(body(httpGet(port, "/experiments?status=failed"))["total"], 1);
  EXPECT_EQ(metric(port, "herdlab_experiments{status=\"running\"}"), 0);
  EXPECT_EQ(metric(port, "herdlab_experiments{status=\"failed\"}"), 1);
  EXPECT_EQ(metric(port, "herdlab_running_experiments"), 0);
  EXPECT_EQ(metric(port, "herdlab_statuses_unstored"), 1);
  // a change is refused, saying why, and nothing is stored
  const HttpReply refused = httpPostJson(port, "/experiments", small("refused").dump());
  EXPECT_EQ(refused.status, 503) << refused.body;
  EXPECT_NE(refused.body.find("read-only"), std::string::npos) << refused.body;
  EXPECT_FALSE(refused.header("retry-after").empty());
  const HttpReply no_resume = httpChange(port, "POST", self + "/resume");
  EXPECT_EQ(no_resume.status, 503) << no_resume.body;

  // writes go through again: the held status is stored within a few seconds (tried every 2 s)
  std::filesystem::remove(flag);
  ASSERT_TRUE(waitFor([&] {
    e = body(httpGet(port, self));
    return e["status_stored"] == true;
  })) << e.dump();
  EXPECT_EQ(e["status"], "failed");
  EXPECT_EQ(storedStatus(f.db, id), "failed");
  EXPECT_EQ(metric(port, "herdlab_statuses_unstored"), 0);
  // and it goes on from what was committed
  const long committed = e["progress"]["done"].get<long>();
  EXPECT_GT(committed, 0);
  const HttpReply resumed = httpChange(port, "POST", self + "/resume");
  ASSERT_EQ(resumed.status, 202) << resumed.body;
  EXPECT_EQ(body(resumed)["progress"]["done"], committed);
  ASSERT_EQ(httpChange(port, "POST", self + "/cancel").status, 202);
  EXPECT_NE(waitForEnd(port, id).find("\"status\":\"cancelled\""), std::string::npos);
  EXPECT_EQ(server.stop(SIGTERM), 0) << server.log();
}

TEST(Durability, BackupCopiesADatabaseInUseIntoOneFile) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = submit(server.port(), small("backed up"));
  ASSERT_NE(waitForEnd(server.port(), id).find("\"status\":\"done\""), std::string::npos);
  const long running = submit(server.port(), longSpec());  // writes go on during the copy
  const std::string dest = f.dir + "/copy.db";
  const ProcessResult made = runProcess({HERDLAB_BIN, "backup", dest, "--db", f.db});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  EXPECT_FALSE(std::filesystem::exists(dest + "-wal"));
  EXPECT_EQ(inFileAlone(dest, "SELECT count(*) || ' ' || group_concat(name) FROM experiments WHERE id = " + std::to_string(id)),
            "1 backed up");
  EXPECT_EQ(inFileAlone(dest, "SELECT count(*) FROM trials WHERE experiment_id = " + std::to_string(id)), "2");
  EXPECT_EQ(inFileAlone(dest, "PRAGMA integrity_check"), "ok");
  // the copy is a database herdlab opens: another server serves the finished experiment
  {
    Fixture g;
    ServerProcess other(dest, g.web);
    EXPECT_EQ(body(httpGet(other.port(), "/experiments/" + std::to_string(id)))["status"], "done");
  }
  // never over a file, never from a database that is not there
  const ProcessResult again = runProcess({HERDLAB_BIN, "backup", dest, "--db", f.db});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.err.find("exists"), std::string::npos) << again.err;
  const ProcessResult none = runProcess({HERDLAB_BIN, "backup", f.dir + "/b.db", "--db", f.dir + "/none.db"});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("no such database"), std::string::npos) << none.err;
  EXPECT_FALSE(std::filesystem::exists(f.dir + "/none.db"));
  EXPECT_EQ(httpChange(server.port(), "POST", "/experiments/" + std::to_string(running) + "/cancel").status, 202);
}

TEST(Durability, ADatabaseWhoseLogIsGoneIsRefusedNotStartedEmpty) {
  Fixture f;
  // a database as one left by a server killed before any checkpoint: the schema and the
  // data are in the log only
  {
    sqlite3* c = nullptr;
    ASSERT_EQ(sqlite3_open(f.db.c_str(), &c), SQLITE_OK);
    int off = 0;
    sqlite3_db_config(c, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, &off);
    ASSERT_EQ(sqlite3_exec(c, "PRAGMA journal_mode = WAL; PRAGMA wal_autocheckpoint = 0; "
                              "CREATE TABLE experiments (id INTEGER PRIMARY KEY, name TEXT); INSERT INTO experiments VALUES (1, 'lost');",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(c);
  }
  ASSERT_TRUE(std::filesystem::exists(f.db + "-wal"));
  std::filesystem::remove(f.db + "-wal");
  std::filesystem::remove(f.db + "-shm");
  const auto size = std::filesystem::file_size(f.db);
  for (const std::vector<std::string>& argv : {std::vector<std::string>{HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--web", f.web},
                                               std::vector<std::string>{HERDLAB_BIN, "backup", f.dir + "/b.db", "--db", f.db}}) {
    const ProcessResult r = runProcess(argv);
    EXPECT_EQ(r.exit_code, 1) << argv[1];
    EXPECT_NE(r.err.find("write-ahead log"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(f.db + "-wal"), std::string::npos) << r.err;
  }
  EXPECT_EQ(std::filesystem::file_size(f.db), size) << "the file is left as it was";
  EXPECT_FALSE(std::filesystem::exists(f.dir + "/b.db"));
}

// A download cut short by a DELETE must not look complete: the chunked body ends without
// its last chunk, and the client sees an error.
TEST(Downloads, ADeleteDuringTrialsCsvCutsTheStreamOff) {
  Fixture f;
  long id = 0;
  {
    ServerProcess server(f.db, f.web);
    id = submit(server.port(), small("big"));
    ASSERT_NE(waitForEnd(server.port(), id).find("\"status\":\"done\""), std::string::npos);
    ASSERT_EQ(server.stop(SIGTERM), 0);
  }
  // 300,000 more trials in its one cell (about 20 MB of CSV: more than the sockets buffer)
  {
    sqlite3* c = nullptr;
    ASSERT_EQ(sqlite3_open(f.db.c_str(), &c), SQLITE_OK);
    const std::string sql = "WITH RECURSIVE n(i) AS (SELECT 2 UNION ALL SELECT i + 1 FROM n WHERE i < 300001) "
                            "INSERT INTO trials (experiment_id, cell, trial, seed, success, completion_time, fitness) "
                            "SELECT " + std::to_string(id) + ", 0, i, i, 0.5, NULL, 0.25 FROM n";
    ASSERT_EQ(sqlite3_exec(c, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(c);
    sqlite3_close(c);
  }
  ServerProcess server(f.db, f.web);
  RawConnection download(server.port());
  download.send("GET /experiments/" + std::to_string(id) + "/trials.csv HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  ASSERT_TRUE(download.readUntil([](const std::string& got) { return got.size() > 100000; }).size() > 100000);
  // the server is blocked on a full socket now; the experiment goes
  ASSERT_EQ(httpChange(server.port(), "DELETE", "/experiments/" + std::to_string(id)).status, 204);
  const std::string& got = download.readToClose(std::chrono::seconds(30));
  EXPECT_TRUE(download.closed());
  EXPECT_NE(got.find("Transfer-Encoding: chunked"), std::string::npos);
  EXPECT_FALSE(got.size() >= 7 && got.compare(got.size() - 7, 7, "\r\n0\r\n\r\n") == 0) << "the body ended as if complete";
  EXPECT_LT(countLines(got), 300000u) << "it was cut off before the end";
}

TEST(Headers, NoAnswerCanBeFramedOrSniffed) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  for (const std::string target : {"/", "/index.html", "/js/app.js", "/experiments", "/metrics", "/experiments/99", "/experiments.csv"}) {
    const HttpReply r = httpGet(server.port(), target);
    EXPECT_EQ(r.header("x-content-type-options"), "nosniff") << target;
    EXPECT_EQ(r.header("x-frame-options"), "DENY") << target;
    EXPECT_NE(r.header("content-security-policy").find("frame-ancestors 'none'"), std::string::npos) << target;
  }
  // the dashboard runs only its own scripts; an API answer runs nothing at all
  EXPECT_NE(httpGet(server.port(), "/").header("content-security-policy").find("script-src 'self';"), std::string::npos);
  EXPECT_NE(httpGet(server.port(), "/experiments").header("content-security-policy").find("default-src 'none'"), std::string::npos);
}

TEST(Csv, ANameThatIsAFormulaIsWrittenAsText) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const std::string name = R"(=HYPERLINK("https://evil.example","x"))";
  const long id = submit(server.port(), small(name));
  ASSERT_NE(waitForEnd(server.port(), id).find("\"status\":\"done\""), std::string::npos);
  const std::string list = httpGet(server.port(), "/experiments.csv").body;
  EXPECT_NE(list.find(R"csv(,"'=HYPERLINK(""https://evil.example"",""x"")",)csv"), std::string::npos) << list;
  EXPECT_EQ(list.find(",=HYPERLINK"), std::string::npos);
  EXPECT_EQ(list.find(",\"=HYPERLINK"), std::string::npos);
  // a controller whose name starts with '-' is text in trials.csv and cells.csv; numbers stay numbers
  ASSERT_EQ(httpPostJson(server.port(), "/controllers", R"({"name":"-cmd","values":[0,0.1,0.2,0.3,0.4,0.5,0.6,0.7]})").status, 201);
  const long ev = submit(server.port(), {{"kind", "evaluation"}, {"params", {{"controller", "-cmd"}, {"trials", 1}, {"duration", 20}}}});
  ASSERT_NE(waitForEnd(server.port(), ev).find("\"status\":\"done\""), std::string::npos);
  for (const std::string csv : {"/trials.csv", "/cells.csv"}) {
    const std::string text = httpGet(server.port(), "/experiments/" + std::to_string(ev) + csv).body;
    EXPECT_NE(text.find(",\"'-cmd\","), std::string::npos) << csv << "\n" << text;
    EXPECT_EQ(text.find(",-cmd,"), std::string::npos) << csv;
  }
}

}  // namespace
}  // namespace herdlab::testing
