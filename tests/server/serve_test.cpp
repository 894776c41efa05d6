// Small behaviours of the server: /metrics counting 400s under their routes, plain
// English in messages and the log, --host ::1 and localhost, --web that is not there,
// and download names that keep their letters.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

TEST(Serve, MetricsCountA400UnderItsRoute) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  EXPECT_EQ(httpPostJson(server.port(), "/trials", R"({"duration":1600})").status, 400);
  EXPECT_EQ(httpPostJson(server.port(), "/experiments", R"({"kind":"ratio","params":{"trials":0}})").status, 400);
  EXPECT_EQ(httpGet(server.port(), "/experiments/1/results?since=x").status, 404);
  EXPECT_EQ(metric(server.port(), "herdlab_http_requests_total{route=\"/trials\",code=\"400\"}"), 1);
  EXPECT_EQ(metric(server.port(), "herdlab_http_requests_total{route=\"/experiments\",code=\"400\"}"), 1);
  EXPECT_EQ(metric(server.port(), "herdlab_http_requests_total{route=\"other\",code=\"400\"}"), -1);
}

// One spec is bounded as a whole (its trials and its body-seconds), not only field by
// field: a 99,900-cell x 1,000,000-trial sweep is a 400, nothing is stored or queued.
TEST(Serve, ASpecTooLargeAsAWholeIsRefusedNamingItsFieldsAndTheBound) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  json values = json::array();
  for (int i = 0; i < 999; ++i) values.push_back(i * 0.01);
  const json huge = {{"kind", "sweep"}, {"params", {{"controllers", {"A"}}, {"parameters", {{"sensor_half_angle", values}, {"motor_noise", {0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17, 0.18, 0.19, 0.2, 0.21, 0.22, 0.23, 0.24, 0.25, 0.26, 0.27, 0.28, 0.29, 0.3, 0.31, 0.32, 0.33, 0.34, 0.35, 0.36, 0.37, 0.38, 0.39, 0.4, 0.41, 0.42, 0.43, 0.44, 0.45, 0.46, 0.47, 0.48, 0.49, 0.5, 0.51, 0.52, 0.53, 0.54, 0.55, 0.56, 0.57, 0.58, 0.59, 0.6, 0.61, 0.62, 0.63, 0.64, 0.65, 0.66, 0.67, 0.68, 0.69, 0.7, 0.71, 0.72, 0.73, 0.74, 0.75, 0.76, 0.77, 0.78, 0.79, 0.8, 0.81, 0.82, 0.83, 0.84, 0.85, 0.86, 0.87, 0.88, 0.89, 0.9, 0.91, 0.92, 0.93, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99}}}}, {"trials", 1000000}}}};
  for (const std::string target : {"/experiments", "/experiments?dry_run"}) {
    const HttpReply r = httpPostJson(server.port(), target, huge.dump());
    ASSERT_EQ(r.status, 400) << target << r.body;
    const json d = body(r)["error"]["details"];
    ASSERT_EQ(d.size(), 2u) << r.body;
    EXPECT_EQ(d[0]["pointer"], "/params/trials");
    EXPECT_NE(d[0]["problem"].get<std::string>().find("99,900,000,000 trials in all (99,900 cells x 1,000,000 trials)"), std::string::npos) << d[0];
    EXPECT_NE(d[0]["problem"].get<std::string>().find("10,000,000"), std::string::npos) << d[0];
    EXPECT_EQ(d[1]["pointer"], "/params/duration");
  }
  EXPECT_EQ(body(httpGet(server.port(), "/experiments"))["total"], 0);
  EXPECT_EQ(server.stop(SIGTERM), 0);
  // the operator's bounds
  ServerProcess strict(f.db, f.web, {"--max-spec-trials", "20", "--max-spec-body-seconds", "5000"});
  const auto spec = [](int trials, int duration) {
    return json{{"kind", "evaluation"}, {"params", {{"trials", trials}, {"duration", duration}}}}.dump();  // 3 + 5 + 5 bodies
  };
  const HttpReply many = httpPostJson(strict.port(), "/experiments", spec(21, 10));
  EXPECT_EQ(many.status, 400);
  EXPECT_EQ(body(many)["error"]["details"][0]["pointer"], "/params/trials");
  EXPECT_NE(many.body.find("--max-spec-trials"), std::string::npos);
  const HttpReply long_ = httpPostJson(strict.port(), "/experiments", spec(20, 20));  // 20 x 20 s x 13 = 5,200
  EXPECT_EQ(long_.status, 400);
  EXPECT_EQ(body(long_)["error"]["details"][0]["pointer"], "/params/duration");
  EXPECT_NE(long_.body.find("5,200 body-seconds"), std::string::npos) << long_.body;
  EXPECT_EQ(httpPostJson(strict.port(), "/experiments", spec(20, 19)).status, 201);
  EXPECT_EQ(runProcess({HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--max-spec-trials", "-1"}).exit_code, 2);
}

TEST(Serve, MessagesInPlainEnglish) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--workers", "1"});
  EXPECT_NE(server.log().find("1 worker, 0 experiments resumed"), std::string::npos) << server.log();
  const long id = submit(server.port(), {{"kind", "evaluation"}, {"params", {{"trials", 1}, {"duration", 5}}}});
  waitForEnd(server.port(), id);
  const HttpReply r = httpGet(server.port(), "/experiments/" + std::to_string(id) + "/generations.csv");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(body(r)["error"]["message"], "an evaluation experiment has no generations.csv");
}

TEST(Serve, NonAsciiNamesKeepTheirLettersInTheDownloadName) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const long id = submit(server.port(), {{"kind", "evaluation"}, {"name", "résumé Ω/1"}, {"params", {{"trials", 1}, {"duration", 5}}}});
  waitForEnd(server.port(), id);
  EXPECT_EQ(httpGet(server.port(), "/experiments/" + std::to_string(id) + "/trials.csv").header("content-disposition"),
            "attachment; filename=\"experiment-1-r_sum____1-trials.csv\"; "
            "filename*=UTF-8''experiment-1-r%C3%A9sum%C3%A9_%CE%A9_1-trials.csv");
}

TEST(Serve, HostsByNameOrIpv6AndAWebFolderThatIsThere) {
  {
    Fixture f;
    ServerProcess v6(f.db, f.web, {}, "::1");
    EXPECT_NE(v6.log().find("serving on http://[::1]:" + std::to_string(v6.port()) + " "), std::string::npos) << v6.log();
    RawConnection c(v6.port(), "::1");
    c.send("GET /health HTTP/1.1\r\nHost: [::1]:" + std::to_string(v6.port()) + "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(c.readToClose().substr(0, 12), "HTTP/1.1 200");
  }
  {
    Fixture f;
    ServerProcess named(f.db, f.web, {}, "localhost");
    EXPECT_NE(named.log().find("serving on http://localhost:"), std::string::npos) << named.log();
    EXPECT_EQ(httpGet(named.port(), "/health").status, 200);
  }
  Fixture f;
  const ProcessResult missing = runProcess({HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--web", f.dir + "/nonexistent"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("--web"), std::string::npos) << missing.err;
  EXPECT_FALSE(std::filesystem::exists(f.db));
  EXPECT_EQ(runProcess({HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--host", "no-such-host.invalid"}).exit_code, 2);
  EXPECT_EQ(runProcess({HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--allow-host", "a.example:80"}).exit_code, 2);
  for (const char* idle : {"0", "3601", "ten"}) {
    const ProcessResult bad = runProcess({HERDLAB_BIN, "serve", "--port", "0", "--db", f.db, "--checkpoint-idle", idle});
    EXPECT_EQ(bad.exit_code, 2) << idle;
    EXPECT_NE(bad.err.find("--checkpoint-idle"), std::string::npos) << bad.err;
  }
  EXPECT_FALSE(std::filesystem::exists(f.db));
}

}  // namespace
}  // namespace herdlab::testing
