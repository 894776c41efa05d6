// `herdlab simulate` as a user runs it: the real binary, its stdout, stderr and exit code.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bad_flag.h"
#include "run_process.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

ProcessResult simulate(std::vector<std::string> args) {
  args.insert(args.begin(), {HERDLAB_BIN, "simulate"});
  return runProcess(args);
}

TEST(SimulateCli, PrintsOneJsonObjectWithEverything) {
  const ProcessResult r = simulate({"--duration", "20", "--trials", "3", "--seed", "4"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["setup"]["controller"]["name"], "A+P");
  EXPECT_EQ(j["setup"]["world"]["body"]["radius"], 3.7);
  EXPECT_EQ(j["setup"]["world"]["sensor_half_angle"], 2.5);
  EXPECT_EQ(j["setup"]["world"]["init_region"]["shape"], "square");
  ASSERT_EQ(j["trials"].size(), 3u);
  double sum = 0;
  int completed = 0;
  for (int i = 0; i < 3; ++i) {
    const json& t = j["trials"][i];
    EXPECT_EQ(t["index"], i);
    EXPECT_TRUE(t["seed"].is_number_unsigned());
    EXPECT_TRUE(t["completion_time"].is_null() || t["completion_time"].is_number());
    EXPECT_GE(t["success"].get<double>(), 0.0);
    EXPECT_LE(t["success"].get<double>(), 1.0);
    EXPECT_GT(t["fitness"].get<double>(), 0.0);
    sum += t["success"].get<double>();
    completed += t["completion_time"].is_null() ? 0 : 1;
  }
  EXPECT_DOUBLE_EQ(j["mean_success"].get<double>(), sum / 3);
  EXPECT_EQ(j["completed"], completed);
  EXPECT_TRUE(j.contains("std_success") && j.contains("median_completion_time") && j.contains("mean_fitness"));
  // 20 s is too short for 10 elements to all reach the goal: the median is null
  if (completed < 2) {
    EXPECT_TRUE(j["median_completion_time"].is_null());
  }
}

TEST(SimulateCli, FlagsReachTheSetup) {
  const ProcessResult r = simulate({"--duration", "1", "--controller", "0.1,0.2,0.3,0.4,0.5,0.6,0.7,-1",
                                    "--shepherds", "2", "--active", "3", "--passive", "0", "--active-speed", "1.5",
                                    "--sensor-half-angle", "0", "--noise", "goal-fp=0.1,element-fn=0.2",
                                    "--init-side", "200"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json s = json::parse(r.out)["setup"];
  EXPECT_TRUE(s["controller"]["name"].is_null());
  EXPECT_EQ(s["controller"]["values"][7], -1.0);
  EXPECT_EQ(s["shepherds"], 2);
  EXPECT_EQ(s["active"], 3);
  EXPECT_EQ(s["passive"], 0);
  EXPECT_EQ(s["world"]["active"]["speed"], 1.5);
  EXPECT_EQ(s["world"]["sensor_half_angle"], 0.0);
  EXPECT_EQ(s["world"]["sensor_noise"]["goal_fp"], 0.1);
  EXPECT_EQ(s["world"]["sensor_noise"]["element_fn"], 0.2);
  EXPECT_EQ(s["world"]["sensor_noise"]["goal_fn"], 0.0);
  EXPECT_EQ(s["world"]["init_region"]["side"], 200.0);
}

TEST(SimulateCli, SameSeedSameBytesAndThreadsDoNotMatter) {
  const std::string dir = makeTempDir();
  const std::vector<std::string> base = {"--duration", "30", "--trials", "4", "--seed", "77", "--every", "5"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return simulate(a);
  };
  const ProcessResult a = with({"--threads", "1", "--trajectory", dir + "/a.json"});
  const ProcessResult b = with({"--threads", "1", "--trajectory", dir + "/b.json"});
  const ProcessResult c = with({"--threads", "2", "--trajectory", dir + "/c.json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_EQ(a.out, c.out);
  const std::string ta = readFile(dir + "/a.json");
  EXPECT_EQ(ta, readFile(dir + "/b.json"));
  EXPECT_EQ(ta, readFile(dir + "/c.json"));
  const json traj = json::parse(ta);
  EXPECT_EQ(traj["frames"].size(), 30u * 10 / 5 + 1);
  EXPECT_EQ(traj["kinds"].size(), 13u);
  EXPECT_EQ(traj["frames"][0]["readings"].size(), 3u);
  // a different seed starts elsewhere
  const ProcessResult d = simulate({"--duration", "30", "--trials", "4", "--seed", "78"});
  EXPECT_NE(json::parse(d.out)["trials"][0]["fitness"], json::parse(a.out)["trials"][0]["fitness"]);
}


class SimulateBadInput : public ::testing::TestWithParam<BadFlag> {};

TEST_P(SimulateBadInput, ExitsTwoNamingTheFlagWithNothingOnStdout) {
  const ProcessResult r = simulate(GetParam().args);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find(GetParam().named), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Flags, SimulateBadInput,
    ::testing::Values(BadFlag{{"--shepherds", "0"}, "--shepherds"}, BadFlag{{"--shepherds", "x"}, "--shepherds"},
                      BadFlag{{"--active", "-1"}, "--active"}, BadFlag{{"--passive", "-2"}, "--passive"},
                      BadFlag{{"--active", "0", "--passive", "0"}, "--active"},
                      BadFlag{{"--duration", "0"}, "--duration"}, BadFlag{{"--duration", "1.05"}, "--duration"},
                      BadFlag{{"--trials", "0"}, "--trials"}, BadFlag{{"--threads", "0"}, "--threads"},
                      BadFlag{{"--seed", "-3"}, "--seed"}, BadFlag{{"--active-speed", "-1"}, "--active-speed"},
                      BadFlag{{"--sensor-half-angle", "95"}, "--sensor-half-angle"},
                      BadFlag{{"--noise", "goal-fp=1.5"}, "--noise"}, BadFlag{{"--noise", "goal-xx=0.1"}, "--noise"},
                      BadFlag{{"--init-side", "-5"}, "--init-side"}, BadFlag{{"--controller", "B"}, "--controller"},
                      BadFlag{{"--controller", "1,1,1"}, "--controller"},
                      BadFlag{{"--controller", "0,0,0,0,0,0,0,2"}, "--controller"},
                      BadFlag{{"--every", "0", "--trajectory", "/tmp/x"}, "--every"},
                      BadFlag{{"--shepherds", "400", "--active", "400", "--passive", "400"}, "--shepherds"},
                      BadFlag{{"--no-such-flag"}, "--no-such-flag"},
                      // 2^64 was taken as 2^64 - 1: two seeds, one run
                      BadFlag{{"--seed", "18446744073709551616"}, "--seed: must be a whole number from 0 to 18446744073709551615"},
                      BadFlag{{"--controller", "1,1,1,1,1,1,1,nan"}, "got nan"},
                      // a bad --world field is named, and not blamed on a flag that was not given
                      BadFlag{{"--world", R"({"body":{"mass":0}})"}, "--world: /world/body/mass: must lie in"},
                      BadFlag{{"--world", R"({"active":{"speed":"fast"}})"}, "--world: /world/active/speed"},
                      BadFlag{{"--world", R"({"goal":{"x":1e100}})"}, "--world: /world/goal/x"},
                      BadFlag{{"--world", "@/tmp"}, "--world: cannot read /tmp (a JSON file of at most 1 MiB)"},
                      BadFlag{{"--world", "@/dev/zero"}, "--world: cannot read /dev/zero"},
                      BadFlag{{"--noise", "goal-fp=0.1,goal-fp=0.2"}, "goal-fp is given twice"}),
    badFlagName);

}  // namespace
}  // namespace herdlab::testing
