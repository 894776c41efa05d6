// The real `herdlab serve` on 127.0.0.1 with a free port and a temporary database,
// spoken to over HTTP.
#include <signal.h>

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include <boost/asio.hpp>
#include <chrono>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

TEST(Server, SubmitWatchResultsAndEveryCsv) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const json spec = {{"kind", "speed"}, {"name", "speed test"}, {"params", {{"controllers", {"A"}}, {"active_speeds", {0.5, 1}}, {"trials", 3}, {"duration", 20}}}};
  const HttpReply created = httpPostJson(port, "/experiments", spec.dump());
  ASSERT_EQ(created.status, 201) << created.body;
  const json c = body(created);
  EXPECT_EQ(created.header("location"), "/experiments/" + std::to_string(c["id"].get<long>()));
  EXPECT_EQ(c["estimate"]["trials"], 6);
  EXPECT_EQ(c["links"]["cells_csv"], "/experiments/1/cells.csv");

  const std::string events = waitForEnd(port, 1);
  EXPECT_EQ(events.rfind("retry: ", 0), 0u);
  EXPECT_NE(events.find("event: status"), std::string::npos);
  EXPECT_NE(events.find("\"status\":\"done\""), std::string::npos) << events;
  EXPECT_NE(events.find("event: end"), std::string::npos);

  const json e = body(httpGet(port, "/experiments/1"));
  EXPECT_EQ(e["status"], "done");
  EXPECT_EQ(e["progress"]["done"], 6);
  EXPECT_EQ(e["progress"]["eta_seconds"], 0.0);
  EXPECT_EQ(e["spec"]["params"]["active_speeds"], json({0.5, 1.0}));
  EXPECT_FALSE(e["finished_at"].is_null());
  // what it took beside what was estimated, and /metrics's running error over such runs
  ASSERT_TRUE(e["wall_seconds"].is_number()) << e;
  const double wall = e["wall_seconds"];
  EXPECT_GT(wall, 0.0);
  EXPECT_NEAR(e["estimate_error"].get<double>(), e["estimate"]["wall_seconds"].get<double>() / wall - 1, 1e-9);
  const std::string metrics = httpGet(port, "/metrics").body;
  EXPECT_NE(metrics.find("herdlab_estimate_error{stat=\"mean_abs\"} "), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("herdlab_estimate_experiments " + std::string(wall >= 1 ? "1" : "0") + "\n"), std::string::npos) << metrics;

  const json results = body(httpGet(port, "/experiments/1/results"));
  ASSERT_EQ(results["cells"].size(), 2u);
  EXPECT_EQ(body(httpGet(port, "/experiments/1/results?since=0"))["cells"].size(), 1u);  // only newer cells

  const HttpReply trials = httpGet(port, "/experiments/1/trials.csv");
  EXPECT_EQ(trials.status, 200);
  EXPECT_EQ(trials.header("content-type"), "text/csv; charset=utf-8");
  EXPECT_EQ(trials.header("content-disposition"),
            "attachment; filename=\"experiment-1-speed_test-trials.csv\"; filename*=UTF-8''experiment-1-speed_test-trials.csv");
  EXPECT_EQ(trials.body.substr(0, trials.body.find('\n')),
            "experiment_id,kind,cell,controller,scenario,m,n_a,n_p,active_speed,trial,seed,success,completion_time,fitness");
  EXPECT_EQ(countLines(trials.body), 7u);
  const HttpReply cells = httpGet(port, "/experiments/1/cells.csv");
  EXPECT_EQ(countLines(cells.body), 3u);
  EXPECT_EQ(httpGet(port, "/experiments/1/generations.csv").status, 404);  // not an evolution

  const json list = body(httpGet(port, "/experiments?kind=speed&status=done&name=speed"));
  EXPECT_EQ(list["total"], 1);
  EXPECT_EQ(list["experiments"][0]["id"], 1);
  EXPECT_EQ(body(httpGet(port, "/experiments?kind=ratio"))["total"], 0);
  EXPECT_EQ(httpChange(port, "DELETE", "/experiments/1").status, 204);
  EXPECT_EQ(httpGet(port, "/experiments/1").status, 404);
}

// Results made by other processes show up: a run made elsewhere and imported, and a
// `herdlab run` (as MPI's rank 0 would) writing into the server's own database.
TEST(Server, ExperimentsOfOtherProcessesAppear) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const json a = {{"kind", "speed"}, {"params", {{"controllers", {"A"}}, {"active_speeds", {0.5, 1}}, {"trials", 3}, {"duration", 20}}}};
  std::ofstream(f.dir + "/a.json") << a.dump();
  const ProcessResult made = runProcess({HERDLAB_BIN, "run", f.dir + "/a.json", "--db", f.dir + "/cluster.db", "--csv",
                                         f.dir + "/csv", "--out", f.dir + "/a-results.json"});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  const ProcessResult imported = runProcess({HERDLAB_BIN, "import", f.dir + "/a-results.json", "--db", f.db});
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_EQ(body(httpGet(port, "/experiments/1"))["status"], "done");
  EXPECT_EQ(httpGet(port, "/experiments/1/trials.csv").body, readFile(f.dir + "/csv/trials.csv"));
  EXPECT_EQ(httpGet(port, "/experiments/1/cells.csv").body, readFile(f.dir + "/csv/cells.csv"));

  // herdlab run into the server's database: its commits reach the event stream
  const json b = {{"kind", "speed"}, {"params", {{"controllers", {"A+P"}}, {"active_speeds", {1}}, {"trials", 300}, {"duration", 150}}}};
  std::ofstream(f.dir + "/b.json") << b.dump();
  ProcessResult run;
  // a failed assertion below leaves the test with the run killed and its thread joined
  std::atomic<bool> abandoned{false};
  std::thread cli([&] { run = runProcessKilledWhen({HERDLAB_BIN, "run", f.dir + "/b.json", "--db", f.db}, [&] { return abandoned.load(); }); });
  struct Abandon {
    std::atomic<bool>& flag;
    std::thread& thread;
    const ProcessResult& run;
    ~Abandon() {
      flag = true;
      if (thread.joinable()) thread.join();
      if (::testing::Test::HasFailure()) std::cerr << "herdlab run's stderr:\n" << run.err << "\n";
    }
  } abandon{abandoned, cli, run};
  // until it has committed something, and is far from done
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  long done = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const HttpReply r = httpGet(port, "/experiments/2");
    if (r.status == 200 && (done = body(r)["progress"]["done"].get<long>()) > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(done, 0);
  ASSERT_LT(done, 150) << "the run is too quick to be watched";
  // the server cannot cancel what another process runs, and says so
  const HttpReply cancel = httpPostJson(port, "/experiments/2/cancel", "");
  EXPECT_EQ(cancel.status, 409);
  EXPECT_NE(cancel.body.find("being run by another process"), std::string::npos) << cancel.body;
  std::string events;
  try {
    events = waitForEnd(port, 2);
  } catch (const std::exception& e) {  // no end within the minute: what did the run say?
    ADD_FAILURE() << e.what();
    abandoned = true;
  }
  cli.join();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(events.find("event: progress"), std::string::npos) << events;
  EXPECT_NE(events.find("\"eta_seconds\""), std::string::npos) << events;  // the list's ETA goes on with it
  EXPECT_NE(events.find("\"status\":\"done\""), std::string::npos) << events;
  EXPECT_NE(events.find("event: end"), std::string::npos) << events;
  EXPECT_EQ(countLines(httpGet(port, "/experiments/2/trials.csv").body), 301u);
}

// A test that dies takes its server with it (were it left, ctest would wait for ever on
// the output the two share): the death test's child starts one and aborts. (Without it,
// this test too waits, in EXPECT_DEATH, until ctest's timeout fails it.)
TEST(Server, AServerDiesWithTheTestThatStartedIt) {
  // forked here, not run again from the start (the threadsafe style): it writes into this
  // test's folder
  GTEST_FLAG_SET(death_test_style, "fast");
  Fixture f;
  const std::string pid_file = f.dir + "/server.pid";
  EXPECT_DEATH(
      {
        ServerProcess server(f.db, f.web);
        std::ofstream(pid_file) << server.pid() << "\n";
        std::abort();
      },
      "");
  const std::string pid_text = readFile(pid_file);
  ASSERT_FALSE(pid_text.empty()) << "the death test's child wrote no pid";
  const pid_t pid = static_cast<pid_t>(std::stol(pid_text));
  ASSERT_GT(pid, 0);
  // gone, or a zombie nobody has reaped yet
  const auto gone = [&] {
    const std::optional<ProcessStat> stat = processStat(pid);
    return !stat || stat->state == 'Z' || stat->state == 'X';
  };
  EXPECT_TRUE(waitFor(gone, std::chrono::seconds(10))) << "herdlab serve " << pid << " outlived its test";
  if (!gone()) kill(pid, SIGKILL);
}

// A herdlab run killed half-way leaves its experiment "running" with nobody on it; the
// server (started before, so it did not resume it) can cancel that one.
TEST(Server, CancelsAnExperimentNobodyRuns) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const json spec = {{"kind", "speed"}, {"params", {{"controllers", {"A+P"}}, {"active_speeds", {1}}, {"trials", 300}, {"duration", 150}}}};
  std::ofstream(f.dir + "/s.json") << spec.dump();
  const ProcessResult killed = runProcessKilledWhen({HERDLAB_BIN, "run", f.dir + "/s.json", "--db", f.db}, [&] {
    const HttpReply r = httpGet(port, "/experiments/1");
    return r.status == 200 && body(r)["progress"]["done"].get<long>() > 0;
  });
  ASSERT_EQ(killed.exit_code, 128 + 9) << "it finished before it was killed";
  EXPECT_EQ(body(httpGet(port, "/experiments/1"))["status"], "running");
  const HttpReply cancel = httpPostJson(port, "/experiments/1/cancel", "");
  EXPECT_EQ(cancel.status, 200) << cancel.body;
  EXPECT_EQ(body(httpGet(port, "/experiments/1"))["status"], "cancelled");
  EXPECT_EQ(httpChange(port, "DELETE", "/experiments/1").status, 204);  // and then delete it
}

TEST(Server, EvolutionStreamsGenerationsAndSavesItsController) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = submit(server.port(), {{"kind", "evolution"},
                                         {"params", {{"generations", 3}, {"population", 4}, {"trials", 2}, {"duration", 200}, {"runs", 2},
                                                     {"post_evaluations", 2}, {"controller_name", "quick-evo"}}}});
  // the stream is live: it carries the generations finished after it connected, in order,
  // the last one being run 1's generation 3 (results?since gives the history)
  const std::string events = waitForEnd(server.port(), id);
  std::vector<json> gens;
  for (std::size_t at = events.find("event: generation\ndata: "); at != std::string::npos;
       at = events.find("event: generation\ndata: ", at + 1)) {
    const std::size_t start = at + std::string("event: generation\ndata: ").size();
    gens.push_back(json::parse(events.substr(start, events.find('\n', start) - start)));
  }
  ASSERT_GE(gens.size(), 1u) << events;
  EXPECT_NE(events.find("\"eta_seconds\""), std::string::npos) << events;  // in the pool's progress events too
  EXPECT_LE(gens.size(), 6u);
  EXPECT_EQ(gens.back()["run"], 1);
  EXPECT_EQ(gens.back()["generation"], 3);
  for (std::size_t i = 1; i < gens.size(); ++i)
    EXPECT_EQ(gens[i]["run"].get<int>() * 3 + gens[i]["generation"].get<int>(),
              gens[i - 1]["run"].get<int>() * 3 + gens[i - 1]["generation"].get<int>() + 1);
  const json r = body(httpGet(server.port(), "/experiments/1/results"));
  EXPECT_EQ(r["generations"].size(), 6u);
  EXPECT_EQ(r["runs"].size(), 2u);
  EXPECT_EQ(r["final_controller"]["name"], "quick-evo");
  EXPECT_EQ(body(httpGet(server.port(), "/experiments/1/results?since=3"))["generations"].size(), 2u);
  const HttpReply g = httpGet(server.port(), "/experiments/1/generations.csv");
  EXPECT_EQ(countLines(g.body), 7u);
  const json saved = body(httpGet(server.port(), "/controllers/quick-evo"));
  EXPECT_EQ(saved["source"], "evolved");
  EXPECT_EQ(saved["values"], r["final_controller"]["values"]);
  EXPECT_EQ(httpGet(server.port(), "/experiments/1/cells.csv").status, 404);
}

TEST(Server, EveryErrorCodeWithItsJsonBody) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  auto expectError = [](const HttpReply& r, int status) -> json {
    EXPECT_EQ(r.status, status) << r.body;
    const json j = json::parse(r.body, nullptr, false);
    EXPECT_TRUE(j.is_object()) << r.body;
    if (!j.is_object()) return json::object();
    EXPECT_TRUE(j["error"]["message"].is_string());
    EXPECT_TRUE(j["error"]["details"].is_array());
    return j;
  };
  expectError(httpPostJson(port, "/experiments", "{\"kind\": "), 400);
  const json invalid = expectError(httpPostJson(port, "/experiments", R"({"kind":"ratio","params":{"trials":0,"bogus":1}})"), 400);
  std::set<std::string> pointers;
  for (const json& d : invalid["error"]["details"]) pointers.insert(d["pointer"].get<std::string>());
  EXPECT_TRUE(pointers.count("/params/trials"));
  EXPECT_TRUE(pointers.count("/params/bogus"));
  // a key given twice is refused where it is, not taken last-one-wins
  const json twice = expectError(httpPostJson(port, "/experiments", R"({"kind":"evaluation","kind":"sweep"})"), 400);
  EXPECT_EQ(twice["error"]["details"][0]["pointer"], "/kind") << twice;
  const std::string deep = R"({"kind":"evaluation","params":{"trials":)" + std::string(200000, '[') + std::string(200000, ']') + "}}";
  expectError(httpPostJson(port, "/experiments?dry_run=true", deep), 400);  // it used to crash the server
  expectError(httpPostJson(port, "/experiments/1/cancel", R"({"a":1,"a":2})"), 400);
  expectError(httpPostJson(port, "/experiments", std::string(1024 * 1024 + 10, ' ')), 413);
  expectError(httpRequest(port, "POST", "/experiments", "{}", {{"Content-Type", "text/plain"}}), 415);
  expectError(httpGet(port, "/experiments/99"), 404);
  expectError(httpGet(port, "/experiments/abc"), 404);
  expectError(httpGet(port, "/no/such/route"), 404);
  expectError(httpRequest(port, "POST", "/no/such/route", "{}"), 404);
  const HttpReply wrong = httpRequest(port, "PUT", "/experiments/1");
  expectError(wrong, 405);
  EXPECT_EQ(wrong.header("allow"), "GET, DELETE, PATCH");
  expectError(httpGet(port, "/experiments?limit=0"), 400);
  expectError(httpGet(port, "/experiments?status=sleeping"), 400);

  // dry run: valid, with an estimate, and nothing queued
  const HttpReply dry = httpPostJson(port, "/experiments?dry_run=true", R"({"kind":"ratio","params":{"trials":2}})");
  EXPECT_EQ(dry.status, 200);
  EXPECT_EQ(body(dry)["estimate"]["trials"], 3 * 11 * 2);  // controllers x active counts x trials
  EXPECT_EQ(body(httpGet(port, "/experiments"))["total"], 0);

  // a running experiment can be cancelled, not deleted
  const long id = submit(port, {{"kind", "ratio"}, {"params", {{"trials", 100}, {"duration", 1500}}}});
  expectError(httpChange(port, "DELETE", "/experiments/" + std::to_string(id)), 409);
  EXPECT_EQ(httpChange(port, "POST", "/experiments/" + std::to_string(id) + "/cancel").status, 202);
  EXPECT_NE(waitForEnd(port, id).find("\"status\":\"cancelled\""), std::string::npos);
  expectError(httpChange(port, "POST", "/experiments/" + std::to_string(id) + "/cancel"), 409);
  EXPECT_EQ(httpChange(port, "DELETE", "/experiments/" + std::to_string(id)).status, 204);

  // controllers
  EXPECT_EQ(body(httpGet(port, "/controllers"))["controllers"].size(), 3u);
  EXPECT_EQ(body(httpGet(port, "/controllers/A+P"))["values"][0], 0.592);
  const HttpReply added = httpPostJson(port, "/controllers", R"({"name":"mine","values":[0,0.1,0.2,0.3,0.4,0.5,0.6,0.7]})");
  EXPECT_EQ(added.status, 201) << added.body;
  EXPECT_EQ(added.header("location"), "/controllers/mine");
  expectError(httpPostJson(port, "/controllers", R"({"name":"mine","values":[0,0,0,0,0,0,0,0]})"), 409);
  expectError(httpPostJson(port, "/controllers", R"({"name":"bad name!","values":[0,0,0,0,0,0,0,2]})"), 400);
  for (const char* dots : {".", ".."}) {  // a name GET /controllers/{name} could not reach
    const json refused = expectError(httpPostJson(port, "/controllers", std::string(R"({"name":")") + dots + R"(","values":[0,0,0,0,0,0,0,0]})"), 400);
    EXPECT_EQ(refused["error"]["details"][0]["pointer"], "/name") << refused;
  }
  expectError(httpGet(port, "/controllers/nobody"), 404);
  // a stored controller works in a spec
  EXPECT_EQ(httpPostJson(port, "/experiments?dry_run=true", R"({"kind":"evaluation","params":{"controller":"mine"}})").status, 200);

  // one synchronous trial, with frames for a replay
  const HttpReply t = httpPostJson(port, "/trials", R"({"controller":"P","duration":10,"trajectory":{"every":10}})");
  ASSERT_EQ(t.status, 200) << t.body;
  EXPECT_EQ(body(t)["trajectory"]["frames"].size(), 11u);
  EXPECT_EQ(body(t)["trials"].size(), 1u);
  expectError(httpPostJson(port, "/trials", R"({"duration":1600})"), 400);
  expectError(httpPostJson(port, "/trials", R"({"shepherds":100,"active":100,"passive":51,"world":{"init_region":{"side":3000}}})"), 400);
  // a goal beyond what Box2D can hold is refused by name (it used to abort the server)
  const json far = expectError(httpPostJson(port, "/experiments", R"({"kind":"evaluation","world":{"goal":{"x":1e100}},"params":{"trials":1,"duration":1}})"), 400);
  EXPECT_NE(far.dump().find("/world/goal/x"), std::string::npos) << far.dump();
  expectError(httpPostJson(port, "/trials", R"({"duration":1,"world":{"goal":{"y":-1e100}}})"), 400);
  EXPECT_EQ(httpGet(port, "/health").status, 200);
}

TEST(Server, PresetsOfThePublishedStudy) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const json presets = body(httpGet(server.port(), "/presets"))["presets"];
  std::set<std::string> full, quick;
  for (const json& p : presets) {
    (p["quick"].get<bool>() ? quick : full).insert(p["name"].get<std::string>());
    EXPECT_FALSE(p["title"].get<std::string>().empty());
    // what scale it is and how long it takes
    EXPECT_NE(p["description"].get<std::string>().find(" here"), std::string::npos) << p["name"];
    // each is a valid spec the server would accept
    EXPECT_EQ(httpPostJson(server.port(), "/experiments?dry_run=true", p["spec"].dump()).status, 200) << p["name"];
    if (p["quick"].get<bool>()) {
      EXPECT_LT(p["estimate"]["wall_seconds"].get<double>(), 15 * 60) << p["name"];  // minutes, not hours
    }
  }
  const std::set<std::string> names = {"evolution-A", "evolution-P", "evolution-AP", "generalization", "ratio", "speed", "noise"};
  EXPECT_EQ(full, names);
  EXPECT_EQ(quick, names);
}

TEST(Server, StaticFilesWithoutEscape) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const HttpReply index = httpGet(port, "/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.header("content-type"), "text/html; charset=utf-8");
  EXPECT_EQ(httpGet(port, "/js/app.js").header("content-type"), "text/javascript; charset=utf-8");
  for (const std::string target : {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/js/%2E%2E/%2e%2e/secret.txt",
                                   "/..%2fsecret.txt", "/js/..%5c..%5csecret.txt"}) {
    const std::string reply = rawExchange(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(reply.substr(0, 12), "HTTP/1.1 404") << target << ": " << reply.substr(0, 40);
    EXPECT_EQ(reply.find("not for the web"), std::string::npos) << target;
  }
  EXPECT_EQ(httpGet(port, "/openapi.json").header("content-type"), "application/json");
}

TEST(Server, MalformedHttpGets400AndAClosedConnection) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const std::string reply = rawExchange(server.port(), "THIS IS NOT HTTP\r\n\r\n");
  EXPECT_EQ(reply.substr(0, 12), "HTTP/1.1 400");
  EXPECT_NE(reply.find("Connection: close"), std::string::npos);
  const std::string bad_length = rawExchange(server.port(), "POST /experiments HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: zz\r\n\r\n");
  EXPECT_EQ(bad_length.substr(0, 12), "HTTP/1.1 400");
  const std::string huge_header = rawExchange(server.port(), "GET / HTTP/1.1\r\nX: " + std::string(20000, 'a') + "\r\n\r\n");
  EXPECT_EQ(huge_header.substr(0, 12), "HTTP/1.1 431");
  // and the server goes on serving
  EXPECT_EQ(httpGet(server.port(), "/health").status, 200);
}

TEST(Server, SlowClientsAreDropped) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--request-timeout", "1"});
  // half a request, then silence: 408 and a closed connection after the timeout
  const auto t0 = std::chrono::steady_clock::now();
  const std::string reply = rawExchange(server.port(), "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(reply.substr(0, 12), "HTTP/1.1 408") << reply;
  EXPECT_LT(waited, 5.0);  // dropped, not held for the client's 10 s
  EXPECT_EQ(httpGet(server.port(), "/health").status, 200);
}

TEST(Server, TokenGuardsChangesNotReads) {
  Fixture f;
  std::ofstream(f.dir + "/token") << "s3cret-0123456789abcdef\n";
  ServerProcess server(f.db, f.web, {"--token-file", f.dir + "/token"});
  const unsigned short port = server.port();
  const HttpReply denied = httpPostJson(port, "/experiments", R"({"kind":"evaluation"})");
  EXPECT_EQ(denied.status, 401);
  EXPECT_EQ(denied.header("www-authenticate"), "Bearer");
  EXPECT_EQ(httpPostJson(port, "/experiments", R"({"kind":"evaluation"})", {{"Authorization", "Bearer wrong"}}).status, 401);
  EXPECT_EQ(httpPostJson(port, "/controllers", R"({"name":"x","values":[0,0,0,0,0,0,0,0]})").status, 401);
  EXPECT_EQ(httpGet(port, "/experiments").status, 200);
  EXPECT_EQ(httpGet(port, "/controllers").status, 200);
  const long id = submit(port, {{"kind", "evaluation"}, {"params", {{"trials", 2}, {"duration", 5}}}}, {{"Authorization", "Bearer s3cret-0123456789abcdef"}});
  EXPECT_EQ(id, 1);
  EXPECT_EQ(httpChange(port, "DELETE", "/experiments/1").status, 401);
}

// A token stays out of the process list, and is long enough not to be guessed.
TEST(Server, ATokenFromAFileOrTheEnvironmentOfSixteenCharactersAtLeast) {
  Fixture f;
  auto serve = [&](std::vector<std::string> extra) {
    // stops after the token, at the dashboard folder that is not there
    std::vector<std::string> argv = {HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--web", f.dir + "/nonexistent"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return runProcess(argv);
  };
  std::ofstream(f.dir + "/short") << "s3cret\n";
  const ProcessResult short_file = serve({"--token-file", f.dir + "/short"});
  EXPECT_EQ(short_file.exit_code, 2);
  EXPECT_NE(short_file.err.find("at least 16"), std::string::npos) << short_file.err;
  const ProcessResult short_flag = serve({"--token", "s3cret"});
  EXPECT_EQ(short_flag.exit_code, 2);
  EXPECT_NE(short_flag.err.find("/proc/PID/cmdline"), std::string::npos) << "a warning about the flag: " << short_flag.err;
  EXPECT_EQ(serve({"--token-file", f.dir + "/none"}).exit_code, 2);
  std::ofstream(f.dir + "/empty") << "  \n";
  const ProcessResult empty = serve({"--token-file", f.dir + "/empty"});
  EXPECT_EQ(empty.exit_code, 2) << "an empty file is no token, not no protection";
  EXPECT_NE(empty.err.find("empty"), std::string::npos) << empty.err;
  std::ofstream(f.dir + "/long") << "0123456789abcdef\n";
  EXPECT_EQ(serve({"--token-file", f.dir + "/long", "--token", "0123456789abcdef"}).exit_code, 2);
  const ProcessResult good = serve({"--token-file", f.dir + "/long"});
  EXPECT_NE(good.err.find("--web"), std::string::npos) << "the token passed, the folder did not: " << good.err;
  EXPECT_EQ(good.err.find("token"), std::string::npos) << good.err;
}

TEST(Server, BeyondLoopbackOnlyWithAToken) {
  Fixture f;
  const ProcessResult r = runProcess({HERDLAB_BIN, "serve", "--host", "0.0.0.0", "--port", "0", "--db", f.db});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("needs a token"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(f.db));
  EXPECT_EQ(runProcess({HERDLAB_BIN, "serve", "--port", "70000"}).exit_code, 2);
}

TEST(Server, FiftyClientsAtOnceWhileWorkersRun) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long id = submit(port, {{"kind", "ratio"}, {"params", {{"trials", 100}, {"duration", 1500}}}});
  std::atomic<int> ok{0}, bad{0};
  std::vector<std::thread> clients;
  for (int c = 0; c < 50; ++c)
    clients.emplace_back([&, c] {
      for (int k = 0; k < 10; ++k) {
        const std::string target = k % 3 == 0 ? "/experiments/" + std::to_string(id) : k % 3 == 1 ? "/experiments?limit=5" : "/health";
        try {
          const HttpReply r = httpGet(port, target);
          (r.status == 200 && json::accept(r.body) ? ok : bad)++;
        } catch (const std::exception&) {
          bad++;
        }
      }
      (void)c;
    });
  for (auto& t : clients) t.join();
  EXPECT_EQ(ok.load(), 500);
  EXPECT_EQ(bad.load(), 0);
  const json e = body(httpGet(port, "/experiments/" + std::to_string(id)));
  EXPECT_EQ(e["status"], "running");  // the workers were busy throughout
  const std::string metrics = httpGet(port, "/metrics").body;
  EXPECT_NE(metrics.find("herdlab_http_requests_total{route=\"/health\",code=\"200\"}"), std::string::npos);
  EXPECT_NE(metrics.find("herdlab_experiments{status=\"running\"} 1"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("herdlab_workers 2"), std::string::npos);
}

// SIGTERM or SIGKILL mid-experiment, restart on the same database: it resumes and ends
// with the same trials as an uninterrupted run.
void interruptAndResume(int sig) {
  const json spec = {{"kind", "sweep"}, {"seed", 3},
                     {"params", {{"controllers", {"A+P", "P"}}, {"parameters", {{"sensor_half_angle", {0, 2.5}}}}, {"trials", 40}, {"duration", 100}}}};
  Fixture ref, f;
  std::string expected;
  {
    ServerProcess server(ref.db, ref.web);
    submit(server.port(), spec);
    waitForEnd(server.port(), 1);
    expected = httpGet(server.port(), "/experiments/1/trials.csv").body;
  }
  {
    ServerProcess server(f.db, f.web);
    submit(server.port(), spec);
    // wait until some trials are committed, then interrupt
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (body(httpGet(server.port(), "/experiments/1"))["progress"]["done"].get<long>() < 32 &&
           std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const int code = server.stop(sig, 10);
    if (sig == SIGTERM) {
      EXPECT_EQ(code, 0) << server.log();
      EXPECT_NE(server.log().find("stopped"), std::string::npos);
    } else {
      EXPECT_EQ(code, 128 + SIGKILL);
    }
  }
  ServerProcess again(f.db, f.web);
  EXPECT_NE(again.log().find("1 experiment resumed"), std::string::npos) << again.log();
  const json before = body(httpGet(again.port(), "/experiments/1"));
  EXPECT_GT(before["progress"]["done"].get<long>(), 0);
  EXPECT_NE(waitForEnd(again.port(), 1).find("\"status\":\"done\""), std::string::npos);
  EXPECT_EQ(httpGet(again.port(), "/experiments/1/trials.csv").body, expected);
}

TEST(Server, SigtermThenRestartResumes) { interruptAndResume(SIGTERM); }
TEST(Server, SigkillThenRestartResumes) { interruptAndResume(SIGKILL); }

}  // namespace
}  // namespace herdlab::testing
