// `herdlab evolve` as a user runs it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <algorithm>
#include <sstream>

#include "bad_flag.h"
#include "run_process.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

ProcessResult evolve(std::vector<std::string> args) {
  args.insert(args.begin(), {HERDLAB_BIN, "evolve"});
  return runProcess(args);
}

TEST(EvolveCli, WritesCsvJsonAndPlainProgress) {
  const std::string dir = makeTempDir();
  const ProcessResult r = evolve({"--generations", "3", "--population", "6", "--trials", "2", "--duration", "10",
                                  "--runs", "2", "--post-evaluations", "3", "--threads", "2", "--scenario", "active",
                                  "--csv", dir + "/g.csv", "--out", dir + "/e.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);
  EXPECT_EQ(json::parse(readFile(dir + "/e.json")), out);
  EXPECT_EQ(out["setup"]["active"], 10);
  EXPECT_EQ(out["setup"]["passive"], 0);
  ASSERT_EQ(out["runs"].size(), 2u);
  EXPECT_EQ(out["runs"][0]["post_evaluation"]["trials"], 3);
  EXPECT_EQ(out["runs"][0]["stop_reason"], "max_generations");
  EXPECT_EQ(out["final_controller"]["values"].size(), 8u);
  const int best = out["best_run"];
  EXPECT_EQ(out["final_controller"]["values"], out["runs"][best]["best"]["values"]);

  std::istringstream csv(readFile(dir + "/g.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "run,generation,best,median,mean,sigma,v0,v1,v2,v3,v4,v5,v6,v7");
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 13);
  }
  EXPECT_EQ(rows, 6);
  // stderr is not a terminal here: plain progress lines, the last one at 100 %
  EXPECT_NE(r.err.find("100% 78/78 trials"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos);
}

TEST(EvolveCli, SameSeedSameStudyWhateverTheThreads) {
  const std::vector<std::string> base = {"--generations", "2", "--population", "4", "--trials", "2",
                                         "--duration", "10", "--runs", "1", "--post-evaluations", "2"};
  auto with = [&](const std::string& threads) {
    std::vector<std::string> a = base;
    a.insert(a.end(), {"--threads", threads});
    return evolve(a);
  };
  const ProcessResult a = with("1"), b = with("2");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
}

class EvolveBadInput : public ::testing::TestWithParam<BadFlag> {};

TEST_P(EvolveBadInput, ExitsTwoNamingTheFlag) {
  const ProcessResult r = evolve(GetParam().args);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find(GetParam().named), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Flags, EvolveBadInput,
    ::testing::Values(BadFlag{{"--scenario", "mixed"}, "--scenario"},
                      BadFlag{{"--scenario", "active", "--active", "3"}, "--scenario"},
                      BadFlag{{"--generations", "0"}, "--generations"}, BadFlag{{"--population", "1"}, "--population"},
                      BadFlag{{"--sigma0", "0"}, "--sigma0"}, BadFlag{{"--trials", "0"}, "--trials"},
                      BadFlag{{"--duration", "-1"}, "--duration"}, BadFlag{{"--runs", "0"}, "--runs"},
                      BadFlag{{"--post-evaluations", "-1"}, "--post-evaluations"},
                      BadFlag{{"--shepherds", "0"}, "--shepherds"}, BadFlag{{"--threads", "0"}, "--threads"},
                      BadFlag{{"--active", "0", "--passive", "0"}, "--active"},
                      BadFlag{{"--seed", "x"}, "--seed"}),
    badFlagName);

}  // namespace
}  // namespace herdlab::testing
