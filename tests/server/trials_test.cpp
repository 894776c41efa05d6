// POST /trials simulated on the connection's thread, as many at once as
// there were connections, with no bound on compute (one request within the documented
// limits ran 229 s), and went on after its client had gone.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

std::string postRaw(const std::string& body) {
  return "POST /trials HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\n\r\n" + body;
}

TEST(Trials, ARequestIsBoundedInCompute) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  // within the old limits (10 trials, 1,500 s, 250 bodies) but 1.9 million body-seconds
  const HttpReply big = httpPostJson(server.port(), "/trials", R"({"trials":10,"duration":1500,"shepherds":25,"active":50,"passive":50})");
  EXPECT_EQ(big.status, 400) << big.body;
  EXPECT_EQ(body(big)["error"]["details"][0]["pointer"], "/trials");
  EXPECT_NE(big.body.find("body-seconds"), std::string::npos) << big.body;
  // what the dashboard asks for is well inside: its compare (10 x 600 s x 13 bodies) and a replay
  EXPECT_EQ(httpPostJson(server.port(), "/trials", R"({"controller":"A","trials":10,"duration":600,"seed":1})").status, 200);
  EXPECT_EQ(httpPostJson(server.port(), "/trials", R"({"controller":"P","duration":300,"trajectory":{"every":1}})").status, 200);
}

TEST(Trials, BeyondTheBoundA503AndAClientThatLeavesStopsItsTrials) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--workers", "1", "--max-trial-requests", "1"});
  const unsigned short port = server.port();
  // a request at the bound: seconds of simulation on the one worker
  RawConnection first(port);
  first.send(postRaw(R"({"trials":10,"duration":1500,"shepherds":10,"active":5,"passive":5})"));
  ASSERT_TRUE(waitFor([&] { return metric(port, "herdlab_trial_requests_running") == 1; }));
  // a second one meanwhile: told to come back
  const HttpReply second = httpPostJson(port, "/trials", R"({"duration":10})");
  EXPECT_EQ(second.status, 503) << second.body;
  EXPECT_EQ(second.header("retry-after"), "1");
  EXPECT_EQ(metric(port, "herdlab_trial_requests_total{outcome=\"refused\"}"), 1);
  // a comparison reads every trial of two experiments: it waits its turn among the same few
  const HttpReply compare = httpGet(port, "/compare?ids=1,2");
  EXPECT_EQ(compare.status, 503) << compare.body;
  EXPECT_EQ(compare.header("retry-after"), "1");
  EXPECT_NE(compare.body.find("comparisons"), std::string::npos) << compare.body;
  // the first client leaves: its trials stop (the request ends as abandoned) and the
  // worker is free again long before the trials would have finished
  first.close();
  ASSERT_TRUE(waitFor([&] { return metric(port, "herdlab_trial_requests_total{outcome=\"abandoned\"}") == 1; }));
  EXPECT_EQ(metric(port, "herdlab_trial_requests_running"), 0);
  EXPECT_EQ(metric(port, "herdlab_trial_requests_total{outcome=\"done\"}"), 0);
  const HttpReply third = httpPostJson(port, "/trials", R"({"duration":10})");
  EXPECT_EQ(third.status, 200) << third.body;
  EXPECT_EQ(metric(port, "herdlab_trial_requests_total{outcome=\"done\"}"), 1);
}

}  // namespace
}  // namespace herdlab::testing
