// `herdlab evolve` as a user runs it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <algorithm>
#include <fstream>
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
  EXPECT_EQ(out["spec"]["params"]["scenario"], "active");
  ASSERT_EQ(out["runs"].size(), 2u);
  EXPECT_EQ(out["runs"][0]["post_evaluation"]["trials"], 3);
  EXPECT_EQ(out["runs"][0]["stop_reason"], "max_generations");
  EXPECT_EQ(out["final_controller"]["values"].size(), 8u);
  const int best = out["final_controller"]["run"];
  EXPECT_EQ(out["final_controller"]["values"], out["runs"][best]["chosen"]["values"]);

  std::istringstream csv(readFile(dir + "/g.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("experiment_id,run,generation,generation_best,generation_median,generation_mean,sigma,", 0), 0u);
  const auto columns = std::count(line.begin(), line.end(), ',');
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), columns);
  }
  EXPECT_EQ(rows, 6);
  // one line per generation, with its numbers
  EXPECT_NE(r.err.find("run 2/2 gen 3/3: best "), std::string::npos) << r.err;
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

// herdlab evolve and herdlab run of the same evolution are one engine: the same
// generations.csv and the same results, byte for byte.
TEST(EvolveCli, GivesWhatHerdlabRunGivesForTheSameSpec) {
  const std::string dir = makeTempDir();
  const ProcessResult e = evolve({"--generations", "3", "--population", "4", "--trials", "2", "--duration", "10",
                                  "--runs", "2", "--post-evaluations", "3", "--seed", "9", "--selection", "reevaluate",
                                  "--reevaluate-top", "2", "--reevaluate-trials", "2", "--evaluate-every", "2",
                                  "--evaluate-trials", "2", "--csv", dir + "/evolve.csv"});
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const json spec = {{"kind", "evolution"}, {"name", "herdlab evolve"}, {"seed", 9},
                     {"params", {{"generations", 3}, {"population", 4}, {"trials", 2}, {"duration", 10}, {"runs", 2},
                                 {"post_evaluations", 3}, {"selection", "reevaluate"}, {"reevaluate_top", 2},
                                 {"reevaluate_trials", 2}, {"evaluate_every", 2}, {"evaluate_trials", 2}}}};
  std::ofstream(dir + "/spec.json") << spec.dump();
  const ProcessResult r = runProcess({HERDLAB_BIN, "run", dir + "/spec.json", "--db", dir + "/run.db", "--csv", dir,
                                      "--out", dir + "/run.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(readFile(dir + "/evolve.csv"), readFile(dir + "/generations.csv"));
  const json a = json::parse(e.out), b = json::parse(readFile(dir + "/run.json"));
  for (const char* key : {"spec", "generations", "runs", "final_controller"}) EXPECT_EQ(a[key].dump(), b[key].dump()) << key;
  EXPECT_EQ(a["runs"][0]["learning_curve"].size(), 1u);
  EXPECT_EQ(a["runs"][1]["chosen"]["reevaluated"].size(), 2u);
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
                      BadFlag{{"--seed", "x"}, "--seed"},
                      BadFlag{{"--seed", "18446744073709551616"}, "--seed: must be a whole number"}, BadFlag{{"--selection", "luckiest"}, "--selection"},
                      BadFlag{{"--evaluate-every", "-2"}, "--evaluate-every"},
                      BadFlag{{"--reevaluate-top", "0"}, "--reevaluate-top"}),
    badFlagName);

}  // namespace
}  // namespace herdlab::testing
