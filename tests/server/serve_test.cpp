// Issue 12, hole 11: the small ones. /metrics counting 400s under their routes, plain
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
}

}  // namespace
}  // namespace herdlab::testing
