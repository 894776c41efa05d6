// What the dashboard's workbench reads from the real `herdlab serve`: the list
// sorted on the server, a stored trial replayed exactly, /compare, the cells of a
// cancelled experiment, and static files with gzip and ETags.
#include <gtest/gtest.h>

#include <zlib.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "fixture.h"

namespace herdlab::testing {
namespace {

using nlohmann::json;

std::vector<std::string> names(const HttpReply& r) {
  std::vector<std::string> out;
  const json list = body(r);
  for (const json& e : list["experiments"]) out.push_back(e["name"]);
  return out;
}

json tinyEvaluation(const std::string& name, int trials = 1, int duration = 2) {
  return {{"kind", "evaluation"}, {"name", name}, {"params", {{"trials", trials}, {"duration", duration}}}};
}

std::string gunzip(const std::string& packed) {
  z_stream z{};
  EXPECT_EQ(inflateInit2(&z, 15 + 16), Z_OK);
  std::string out(1 << 20, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(packed.data()));
  z.avail_in = static_cast<uInt>(packed.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(inflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  inflateEnd(&z);
  return out;
}

const json* findId(const json& list, long id) {
  for (const json& e : list)
    if (e["id"] == id) return &e;
  return nullptr;
}

TEST(Workbench, TheListIsSortedOnTheServerAcrossPages) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  // submitted in this order; by name the third comes first
  std::vector<long> ids;
  for (const char* n : {"eval P", "Beta", "eval A+P", "alpha"}) ids.push_back(submit(port, tinyEvaluation(n)));
  for (long id : ids) waitForEnd(port, id);
  EXPECT_EQ(names(httpGet(port, "/experiments?sort=name&limit=2")), (std::vector<std::string>{"alpha", "Beta"}));
  EXPECT_EQ(names(httpGet(port, "/experiments?sort=name&limit=2&offset=2")), (std::vector<std::string>{"eval A+P", "eval P"}));
  EXPECT_EQ(names(httpGet(port, "/experiments?sort=name&order=desc&limit=1")), (std::vector<std::string>{"eval P"}));
  // the default stays newest first; created ascending is submission order
  EXPECT_EQ(names(httpGet(port, "/experiments?limit=1")), (std::vector<std::string>{"alpha"}));
  EXPECT_EQ(names(httpGet(port, "/experiments?sort=created&order=asc&limit=1")), (std::vector<std::string>{"eval P"}));
  // every field sorts, and the numeric ones are in order
  for (const char* field : {"kind", "status", "started", "finished", "duration", "estimate", "progress", "trials", "mean_success", "completed"})
    EXPECT_EQ(httpGet(port, std::string("/experiments?sort=") + field).status, 200) << field;
  const json by_success = body(httpGet(port, "/experiments?sort=mean_success&order=asc"))["experiments"];
  ASSERT_EQ(by_success.size(), 4u);
  for (std::size_t i = 1; i < by_success.size(); ++i)
    EXPECT_LE(by_success[i - 1]["mean_success"].get<double>(), by_success[i]["mean_success"].get<double>());
  EXPECT_TRUE(by_success[0].contains("completed_share"));
  // bad values: a 400 that names the parameter
  const HttpReply bad_sort = httpGet(port, "/experiments?sort=colour");
  EXPECT_EQ(bad_sort.status, 400);
  EXPECT_EQ(body(bad_sort)["error"]["details"][0]["pointer"], "sort");
  EXPECT_NE(bad_sort.body.find("mean_success"), std::string::npos) << bad_sort.body;
  const HttpReply bad_order = httpGet(port, "/experiments?sort=name&order=up");
  EXPECT_EQ(bad_order.status, 400);
  EXPECT_EQ(body(bad_order)["error"]["details"][0]["pointer"], "order");
}

TEST(Workbench, TheListHasSummaryColumnsAndKeyParameters) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long eval = submit(port, tinyEvaluation("eval", 4, 120));
  const long evo = submit(port, {{"kind", "evolution"}, {"name", "evo"}, {"params", {{"generations", 2}, {"population", 4}, {"trials", 1},
                                 {"duration", 5}, {"runs", 1}, {"post_evaluations", 3}, {"scenario", "active"}}}});
  waitForEnd(port, eval);
  waitForEnd(port, evo);
  const json list = body(httpGet(port, "/experiments"))["experiments"];
  // an evaluation is one cell: the list's columns are that cell's aggregates
  const json* e = findId(list, eval);
  ASSERT_NE(e, nullptr);
  const json cell = body(httpGet(port, "/experiments/" + std::to_string(eval) + "/results"))["cells"][0];
  EXPECT_EQ((*e)["trials_stored"], 4);
  EXPECT_DOUBLE_EQ((*e)["mean_success"].get<double>(), cell["mean_success"].get<double>());
  EXPECT_DOUBLE_EQ((*e)["completed_share"].get<double>(), cell["completed"].get<double>() / 4);
  EXPECT_EQ((*e)["median_completion_time"], cell["completion_median"]);
  EXPECT_TRUE((*e)["best_fitness"].is_null());
  EXPECT_EQ((*e)["key_params"], json({{"trials", 4}, {"duration", 120.0}, {"controller", "A+P"}, {"m", 3}, {"n_a", 5}, {"n_p", 5}}));
  EXPECT_EQ((*e)["key_params_text"], "4 × 120 s · A+P · m 3 · n_a 5 · n_p 5");
  // an evolution: its best F is the lowest of its generations
  const json* v = findId(list, evo);
  ASSERT_NE(v, nullptr);
  double best = 1e300;
  const json evo_results = body(httpGet(port, "/experiments/" + std::to_string(evo) + "/results"));
  ASSERT_FALSE(evo_results["generations"].empty());
  for (const json& g : evo_results["generations"]) best = std::min(best, g["best"].get<double>());
  EXPECT_DOUBLE_EQ((*v)["best_fitness"].get<double>(), best);
  EXPECT_EQ((*v)["trials_stored"], 3);  // its post-evaluation
  EXPECT_EQ((*v)["key_params"]["scenario"], "active");
  EXPECT_EQ((*v)["key_params"]["generations"], 2);
  EXPECT_NE((*v)["key_params_text"].get<std::string>().find("λ 4"), std::string::npos);
  // both new columns sort, the experiments without a value last
  EXPECT_EQ(names(httpGet(port, "/experiments?sort=best_fitness&order=asc")), (std::vector<std::string>{"evo", "eval"}));
  EXPECT_EQ(names(httpGet(port, "/experiments?sort=best_fitness&order=desc")), (std::vector<std::string>{"evo", "eval"}));
  EXPECT_EQ(httpGet(port, "/experiments?sort=median_completion_time").status, 200);
}

TEST(Workbench, TheListAsCsvWithTheSameFiltersAndSort) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long a = submit(port, tinyEvaluation("b, \"quoted\"", 2));
  const long b = submit(port, tinyEvaluation("a", 3));
  const long c = submit(port, {{"kind", "ratio"}, {"name", "r"}, {"params", {{"controllers", {"A"}}, {"active_counts", {0, 10}}, {"trials", 1}, {"duration", 2}}}});
  for (long id : {a, b, c}) waitForEnd(port, id);
  const HttpReply all = httpGet(port, "/experiments.csv");
  ASSERT_EQ(all.status, 200) << all.body;
  EXPECT_EQ(all.header("content-type"), "text/csv; charset=utf-8");
  EXPECT_EQ(all.header("content-disposition"), "attachment; filename=\"experiments.csv\"");
  EXPECT_EQ(all.body.substr(0, all.body.find('\n')),
            "id,name,kind,status,created_at,started_at,finished_at,wall_seconds,wall_estimate_seconds,wall_eta_seconds,"
            "trials_done,trials_total,trials_stored,mean_success,completed_share,median_completion_time,best_fitness,"
            "trials,trial_duration_simulated_s,key_params,tags,notes");
  EXPECT_EQ(countLines(all.body), 4u);  // every experiment, newest first
  EXPECT_EQ(all.body.substr(all.body.find('\n') + 1, 2), std::to_string(c) + ",");
  EXPECT_NE(all.body.find(",\"b, \"\"quoted\"\"\",evaluation,done,"), std::string::npos) << all.body;
  // trials, duration, then the key parameters
  EXPECT_NE(all.body.find(",1,2.0,\"1 × 2 s · A · m 3 · n 10 · n_a 0, 10\",,\n"), std::string::npos) << all.body;
  // the same filters and sort as the list
  const HttpReply evals = httpGet(port, "/experiments.csv?kind=evaluation&sort=name");
  ASSERT_EQ(countLines(evals.body), 3u);
  EXPECT_EQ(evals.body.substr(evals.body.find('\n') + 1, 4), std::to_string(b) + ",a,");
  EXPECT_EQ(countLines(httpGet(port, "/experiments.csv?limit=1&offset=1").body), 2u);
  // bad input: a 400 in JSON naming what is wrong
  for (const auto& [query, pointer] : std::vector<std::pair<std::string, std::string>>{
           {"sort=colour", "sort"}, {"order=up", "order"}, {"limit=0", "limit"}, {"kind=knitting", "kind"}, {"format=csv", "format"}}) {
    const HttpReply bad = httpGet(port, "/experiments.csv?" + query);
    EXPECT_EQ(bad.status, 400) << query;
    EXPECT_EQ(bad.header("content-type"), "application/json") << query;
    EXPECT_EQ(body(bad)["error"]["details"][0]["pointer"], pointer) << query;
  }
}

TEST(Workbench, AStoredTrialReplaysExactlyWithItsWorldAndSeed) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  // a world override and a large seed: the replay must use both, and any trial index
  const long id = submit(port, {{"kind", "ratio"}, {"seed", 11420645306540834887ULL},
                                {"world", {{"sensor_half_angle", 5}}},
                                {"params", {{"controllers", {"A"}}, {"active_counts", {0, 10}}, {"trials", 3}, {"duration", 20}}}});
  waitForEnd(port, id);
  const std::string base = "/experiments/" + std::to_string(id);
  const json trials = body(httpGet(port, base + "/trials?cell=1"))["trials"];
  ASSERT_EQ(trials.size(), 3u);
  ASSERT_TRUE(trials[2]["seed"].is_string());
  // the seeds are those of trials.csv, digit for digit
  EXPECT_NE(httpGet(port, base + "/trials.csv").body.find("," + trials[2]["seed"].get<std::string>() + ","), std::string::npos);
  const HttpReply r = httpGet(port, base + "/replay?cell=1&trial=2");
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = body(r);
  EXPECT_EQ(j["setup"]["seed"], trials[2]["seed"]);
  EXPECT_EQ(j["setup"]["active"], 10);
  EXPECT_EQ(j["outcome"]["fitness"].get<double>(), j["stored"]["fitness"].get<double>());
  EXPECT_EQ(j["outcome"]["success"].get<double>(), j["stored"]["success"].get<double>());
  EXPECT_EQ(j["outcome"]["completion_time"], j["stored"]["completion_time"]);
  EXPECT_EQ(j["trajectory"]["frames"].size(), 201u);  // every control step of 20 s, and t = 0
  // asked for, the answer comes gzipped: the same JSON, a fraction of the bytes
  EXPECT_EQ(r.header("vary"), "Accept-Encoding");
  EXPECT_EQ(r.header("content-encoding"), "");
  const HttpReply packed = httpRequest(port, "GET", base + "/replay?cell=1&trial=2", "", {{"Accept-Encoding", "gzip, deflate"}});
  ASSERT_EQ(packed.status, 200);
  EXPECT_EQ(packed.header("content-encoding"), "gzip");
  EXPECT_EQ(packed.header("vary"), "Accept-Encoding");
  EXPECT_LT(packed.body.size() * 3, r.body.size());
  EXPECT_EQ(gunzip(packed.body), r.body);
  const HttpReply refused = httpRequest(port, "GET", base + "/replay?cell=1&trial=2", "", {{"Accept-Encoding", "gzip;q=0"}});
  EXPECT_EQ(refused.header("content-encoding"), "");
  EXPECT_EQ(refused.body, r.body);
  // bad and missing values
  const HttpReply missing = httpGet(port, base + "/replay?cell=1");
  EXPECT_EQ(missing.status, 400);
  EXPECT_EQ(body(missing)["error"]["details"][0]["pointer"], "trial");
  EXPECT_EQ(httpGet(port, base + "/replay?cell=1&trial=x").status, 400);
  EXPECT_EQ(httpGet(port, base + "/replay?cell=1&trial=3").status, 404);
  EXPECT_EQ(httpGet(port, base + "/replay?cell=9&trial=0").status, 404);
  EXPECT_EQ(httpGet(port, "/experiments/999/replay?cell=0&trial=0").status, 404);
}

// An answer that grows with the experiment comes a page at a time, whatever its size.
TEST(Workbench, TrialsComeAPageAtATimeInKeyOrder) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long id = submit(port, {{"kind", "ratio"}, {"params", {{"controllers", {"A"}}, {"active_counts", {0, 10}}, {"trials", 5}, {"duration", 2}}}});
  waitForEnd(port, id);
  const std::string base = "/experiments/" + std::to_string(id) + "/trials";
  const json all = body(httpGet(port, base));
  EXPECT_EQ(all["limit"], 1000);  // the default page
  EXPECT_TRUE(all["next_cursor"].is_null());
  ASSERT_EQ(all["trials"].size(), 10u);
  // pages of 3, each after the cursor of the one before, are the whole list in order
  json paged = json::array();
  std::string cursor;
  int pages = 0;
  for (;;) {
    const json page = body(httpGet(port, base + "?limit=3" + (cursor.empty() ? "" : "&cursor=" + cursor)));
    ++pages;
    for (const json& t : page["trials"]) paged.push_back(t);
    if (page["next_cursor"].is_null()) break;
    EXPECT_EQ(page["trials"].size(), 3u);
    cursor = page["next_cursor"];
    ASSERT_LT(pages, 10);
  }
  EXPECT_EQ(pages, 4);
  EXPECT_EQ(paged, all["trials"]);
  // one cell, two at a time
  const json first = body(httpGet(port, base + "?cell=1&limit=2"));
  ASSERT_EQ(first["trials"].size(), 2u);
  const json second = body(httpGet(port, base + "?cell=1&limit=2&cursor=" + first["next_cursor"].get<std::string>()));
  ASSERT_EQ(second["trials"].size(), 2u);
  EXPECT_EQ(second["trials"][0]["cell"], 1);
  EXPECT_EQ(second["trials"][0]["trial"], 2);
  for (const auto& [query, name] : std::vector<std::pair<std::string, std::string>>{
           {"?limit=0", "limit"}, {"?limit=10001", "limit"}, {"?limit=x", "limit"}, {"?cursor=abc", "cursor"}, {"?cursor=1.", "cursor"}, {"?cursor=-1.2", "cursor"}}) {
    const HttpReply bad = httpGet(port, base + query);
    EXPECT_EQ(bad.status, 400) << query;
    EXPECT_EQ(body(bad)["error"]["details"][0]["pointer"], name) << query;
  }
}

// A trajectory in an answer has at most 1,000,000 body-frames: a replay without `every`
// takes the smallest that fits; a smaller one asked for is a 400 that names it.
TEST(Workbench, AReplayAndATrialRequestAreBoundedInSize) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  // a frame every 0.01 s: 60,001 frames of 20 bodies would be 1.2 million
  const long id = submit(port, {{"kind", "evaluation"}, {"world", {{"control_dt", 0.01}}},
                                {"params", {{"shepherds", 10}, {"active", 5}, {"passive", 5}, {"trials", 1}, {"duration", 600}}}});
  waitForEnd(port, id);
  const std::string base = "/experiments/" + std::to_string(id) + "/replay?cell=0&trial=0";
  const HttpReply r = httpGet(port, base);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = body(r);
  EXPECT_EQ(j["trajectory"]["every"], 2);
  EXPECT_EQ(j["trajectory"]["frames"].size(), 30001u);
  EXPECT_EQ(j["outcome"]["fitness"].get<double>(), j["stored"]["fitness"].get<double>());
  const HttpReply small = httpGet(port, base + "&every=1");
  EXPECT_EQ(small.status, 400);
  EXPECT_EQ(body(small)["error"]["details"][0]["pointer"], "every");
  EXPECT_NE(body(small)["error"]["details"][0]["problem"].get<std::string>().find("at least 2"), std::string::npos) << small.body;
  const HttpReply trial = httpPostJson(port, "/trials", R"({"shepherds":100,"active":50,"passive":50,"duration":1500,"trajectory":{"every":1}})");
  EXPECT_EQ(trial.status, 400);
  EXPECT_EQ(body(trial)["error"]["details"][0]["pointer"], "/trajectory/every");
  EXPECT_NE(body(trial)["error"]["details"][0]["problem"].get<std::string>().find("at least 4"), std::string::npos) << trial.body;
}

TEST(Workbench, AnEvolutionsPostEvaluationTrialReplaysWithItsScenario) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  // the run's chosen controller is replayed: under "mean" not its best (that replay once
  // differed from the stored trial)
  for (const char* selection : {"best-ever", "mean"}) {
    const long id = submit(port, {{"kind", "evolution"},
                                  {"params", {{"scenario", "active"}, {"generations", 2}, {"population", 4}, {"trials", 1}, {"duration", 5},
                                              {"runs", 1}, {"post_evaluations", 2}, {"selection", selection}}}});
    waitForEnd(port, id);
    const HttpReply r = httpGet(port, "/experiments/" + std::to_string(id) + "/replay?cell=0&trial=1&every=10");
    ASSERT_EQ(r.status, 200) << r.body;
    const json j = body(r);
    EXPECT_EQ(j["setup"]["active"], 10) << selection;  // the scenario's, not 5 + 5
    EXPECT_EQ(j["setup"]["passive"], 0) << selection;
    EXPECT_EQ(j["outcome"]["fitness"].get<double>(), j["stored"]["fitness"].get<double>()) << selection;
    EXPECT_EQ(j["trajectory"]["frames"].size(), 6u);  // every second of 5 s, and t = 0
    const json run = body(httpGet(port, "/experiments/" + std::to_string(id) + "/results"))["runs"][0];
    EXPECT_EQ(j["setup"]["controller"]["values"], run["chosen"]["values"]) << selection;
    if (std::string(selection) == "mean") {
      EXPECT_NE(run["chosen"]["values"], run["best"]["values"]);
    }
  }
}

// A sweep over sensor_half_angle beside one over sensor_half_angle x init_region.side: the
// first's cells (side 300, its default) pair only with the second's side-300 cells (they
// were paired with its side-100 ones, on the half-angle alone)
TEST(Workbench, CompareMatchesAWorldFieldOnlyOneSideVaries) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long one = submit(port, {{"kind", "sweep"}, {"params", {{"controllers", {"A"}}, {"parameters", {{"sensor_half_angle", {0, 5}}}},
                                                                {"trials", 2}, {"duration", 10}}}});
  const long two = submit(port, {{"kind", "sweep"}, {"params", {{"controllers", {"A"}},
                                                                {"parameters", {{"init_region.side", {100, 300}}, {"sensor_half_angle", {0, 5}}}},
                                                                {"trials", 2}, {"duration", 10}}}});
  for (long id : {one, two}) waitForEnd(port, id);
  const json j = body(httpGet(port, "/compare?ids=" + std::to_string(one) + "," + std::to_string(two)));
  ASSERT_EQ(j["cells"].size(), 2u) << j.dump();
  for (const json& c : j["cells"]) EXPECT_EQ(c["vars"]["init_region.side"], 300.0) << c["vars"];
  EXPECT_EQ(j["cells"][0]["vars"]["sensor_half_angle"], 0.0);
  EXPECT_EQ(j["cells"][1]["vars"]["sensor_half_angle"], 5.0);
}

TEST(Workbench, CompareGivesStatisticsPerCellAsJsonAndCsv) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  auto speed = [&](int seed) {
    std::string name = "s";  // (not "s" + std::to_string(): GCC 12 warns -Wrestrict about it, a false positive)
    name += std::to_string(seed);
    return submit(port, {{"kind", "speed"}, {"name", name}, {"seed", seed},
                         {"params", {{"controllers", {"A"}}, {"active_speeds", {0.5, 1}}, {"trials", 4}, {"duration", 30}}}});
  };
  const long a = speed(1), b = speed(2);
  const long two = submit(port, {{"kind", "speed"}, {"params", {{"controllers", {"A", "P"}}, {"active_speeds", {0.5}}, {"trials", 3}, {"duration", 10}}}});
  const long evo = submit(port, {{"kind", "evolution"}, {"params", {{"generations", 1}, {"population", 4}, {"trials", 1}, {"duration", 5}, {"runs", 1}, {"post_evaluations", 1}}}});
  for (long id : {a, b, two, evo}) waitForEnd(port, id);
  const std::string ids = std::to_string(a) + "," + std::to_string(b);
  const HttpReply r = httpGet(port, "/compare?ids=" + ids);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = body(r);
  EXPECT_TRUE(j["comparable"].get<bool>());
  ASSERT_EQ(j["cells"].size(), 2u);
  for (const json& c : j["cells"]) {
    for (const char* side : {"a", "b"}) {
      const json& s = c[side];
      EXPECT_EQ(s["trials"], 4);
      EXPECT_LE(s["success_ci95"][0].get<double>(), s["mean_success"].get<double>());
      EXPECT_GE(s["success_ci95"][1].get<double>(), s["mean_success"].get<double>());
      EXPECT_TRUE(s.contains("completion_median_ci95"));
    }
    const double u = c["mann_whitney_u"], p = c["mann_whitney_p"];
    EXPECT_GE(u, 0);
    EXPECT_LE(u, 16);
    EXPECT_GT(p, 0);
    EXPECT_LE(p, 1);
    EXPECT_TRUE(c["vars"].contains("active_speed"));
    EXPECT_FALSE(c["vars"].contains("controller"));  // one each: matched without it
  }
  // the p-values Holm-adjusted over the cells compared: each at least its own, at most 1,
  // and in the order of the raw ones
  EXPECT_EQ(j["tests"], 2);
  EXPECT_EQ(j["p_adjustment"], "holm");
  const json& c0 = j["cells"][0];
  const json& c1 = j["cells"][1];
  const bool first_smaller = c0["mann_whitney_p"].get<double>() <= c1["mann_whitney_p"].get<double>();
  const json& lo = first_smaller ? c0 : c1;
  const json& hi = first_smaller ? c1 : c0;
  EXPECT_DOUBLE_EQ(lo["mann_whitney_p_holm"].get<double>(), std::min(1.0, 2 * lo["mann_whitney_p"].get<double>()));
  EXPECT_DOUBLE_EQ(hi["mann_whitney_p_holm"].get<double>(),
                   std::max(lo["mann_whitney_p_holm"].get<double>(), std::min(1.0, hi["mann_whitney_p"].get<double>())));
  const HttpReply csv = httpGet(port, "/compare?ids=" + ids + "&format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.header("content-type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(countLines(csv.body), 3u);
  EXPECT_EQ(csv.body.rfind("scenario,m,n_a,n_p,active_speed,a_trials,a_mean_success,a_success_ci95_low,", 0), 0u) << csv.body.substr(0, 200);
  EXPECT_NE(csv.body.find(",mann_whitney_u,mann_whitney_p,mann_whitney_method,mann_whitney_p_holm\n"), std::string::npos);
  // two controllers of one experiment
  const HttpReply ctl = httpGet(port, "/compare?ids=" + std::to_string(two) + "&controllers=A,P");
  ASSERT_EQ(ctl.status, 200) << ctl.body;
  EXPECT_EQ(body(ctl)["cells"].size(), 1u);
  EXPECT_EQ(body(ctl)["cells"][0]["a"]["trials"], 3);
  // mixing an evolution with a sweep kind says why nothing is drawn
  const HttpReply mixed = httpGet(port, "/compare?ids=" + std::to_string(a) + "," + std::to_string(evo));
  ASSERT_EQ(mixed.status, 200);
  EXPECT_FALSE(body(mixed)["comparable"].get<bool>());
  EXPECT_TRUE(body(mixed)["cells"].empty());
  EXPECT_NE(body(mixed)["notes"][0].get<std::string>().find("evolution"), std::string::npos);
  // bad input: 4xx naming the parameter
  for (const char* bad : {"/compare", "/compare?ids=1", "/compare?ids=1,x", "/compare?ids=1,2,3", "/compare?ids=1,2,"}) {
    const HttpReply e = httpGet(port, bad);
    EXPECT_EQ(e.status, 400) << bad;
    EXPECT_EQ(body(e)["error"]["details"][0]["pointer"], "ids") << bad;
  }
  EXPECT_EQ(body(httpGet(port, "/compare?ids=" + ids + "&format=xml"))["error"]["details"][0]["pointer"], "format");
  EXPECT_EQ(body(httpGet(port, "/compare?ids=" + std::to_string(two) + "&controllers=A"))["error"]["details"][0]["pointer"], "controllers");
  EXPECT_EQ(httpGet(port, "/compare?ids=" + std::to_string(a) + ",999").status, 404);
}

TEST(Workbench, ACancelledExperimentShowsTheCellsItHasTrialsOf) {
  Fixture f;
  ServerProcess server(f.db, f.web, {"--workers", "1"});
  const unsigned short port = server.port();
  const long id = submit(port, {{"kind", "ratio"}, {"params", {{"controllers", {"A"}}, {"active_counts", {0, 10}}, {"trials", 20000}, {"duration", 1500}}}});
  // hours of work: still running when the cancel comes, on any machine
  const std::string base = "/experiments/" + std::to_string(id);
  ASSERT_TRUE(waitFor([&] { return body(httpGet(port, base))["progress"]["done"].get<int>() >= 5; }));
  EXPECT_EQ(httpChange(port, "POST", base + "/cancel").status, 202);
  ASSERT_TRUE(waitFor([&] { return body(httpGet(port, base))["status"] == "cancelled"; }));
  const json results = body(httpGet(port, base + "/results"));
  const std::size_t stored = countLines(httpGet(port, base + "/trials.csv").body) - 1;
  ASSERT_GE(stored, 5u);
  long shown = 0;
  for (const json& c : results["cells"]) shown += c["trials"].get<long>();
  for (const json& c : results["partial_cells"]) {
    EXPECT_TRUE(c["partial"].get<bool>());
    EXPECT_EQ(c["of"], 20000);
    EXPECT_TRUE(c["vars"].contains("n_a"));
    shown += c["trials"].get<long>();
  }
  EXPECT_FALSE(results["partial_cells"].empty());
  EXPECT_EQ(shown, static_cast<long>(stored));
}

TEST(Workbench, StaticFilesAreGzippedAndRevalidated) {
  Fixture f;
  std::filesystem::create_directories(f.web + "/vendor");
  std::ofstream(f.web + "/vendor/lib.js") << "var lib = 1;";
  std::ofstream(f.web + "/vendor/lib.js.gz") << "pretend-gzip";
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const HttpReply plain = httpGet(port, "/vendor/lib.js");
  EXPECT_EQ(plain.body, "var lib = 1;");
  EXPECT_EQ(plain.header("content-encoding"), "");
  EXPECT_EQ(plain.header("cache-control"), "public, max-age=86400");
  const HttpReply packed = httpRequest(port, "GET", "/vendor/lib.js", "", {{"Accept-Encoding", "gzip, deflate, br"}});
  EXPECT_EQ(packed.body, "pretend-gzip");
  EXPECT_EQ(packed.header("content-encoding"), "gzip");
  EXPECT_EQ(packed.header("vary"), "Accept-Encoding");
  EXPECT_NE(packed.header("etag"), plain.header("etag"));
  // revalidation: the same ETag is a 304 without a body
  const HttpReply again = httpRequest(port, "GET", "/vendor/lib.js", "", {{"If-None-Match", plain.header("etag")}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  const HttpReply app = httpGet(port, "/js/app.js");
  EXPECT_EQ(app.header("cache-control"), "no-cache");
  EXPECT_FALSE(app.header("etag").empty());
  // the compressed copy is never served by its own name
  EXPECT_EQ(httpGet(port, "/vendor/lib.js.gz").status, 404);
}

TEST(Workbench, TheDashboardsOwnFilesAreCompressedOnceAndCached) {
  Fixture f;
  std::filesystem::create_directories(f.web + "/js");
  std::string script;
  for (int i = 0; i < 200; ++i) script += "export const x" + std::to_string(i) + " = 'a line of the dashboard';\n";
  std::ofstream(f.web + "/js/big.js") << script;
  std::ofstream(f.web + "/js/small.js") << "export const y = 1;";
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const std::map<std::string, std::string> gzip = {{"Accept-Encoding", "gzip"}};
  const HttpReply packed = httpRequest(port, "GET", "/js/big.js", "", gzip);
  ASSERT_EQ(packed.status, 200);
  EXPECT_EQ(packed.header("content-encoding"), "gzip");
  EXPECT_EQ(packed.header("cache-control"), "no-cache");
  EXPECT_EQ(packed.header("vary"), "Accept-Encoding");
  EXPECT_LT(packed.body.size(), script.size() / 4);
  EXPECT_EQ(gunzip(packed.body), script);
  // the same bytes and ETag again (from memory), a 304 for that ETag
  const HttpReply again = httpRequest(port, "GET", "/js/big.js", "", gzip);
  EXPECT_EQ(again.body, packed.body);
  EXPECT_EQ(again.header("etag"), packed.header("etag"));
  std::map<std::string, std::string> revalidate = gzip;
  revalidate["If-None-Match"] = packed.header("etag");
  EXPECT_EQ(httpRequest(port, "GET", "/js/big.js", "", revalidate).status, 304);
  // without gzip: the file itself, under another ETag; a small file is sent as it is
  const HttpReply plain = httpGet(port, "/js/big.js");
  EXPECT_EQ(plain.body, script);
  EXPECT_NE(plain.header("etag"), packed.header("etag"));
  EXPECT_EQ(httpRequest(port, "GET", "/js/small.js", "", gzip).header("content-encoding"), "");
  // a changed file is compressed anew
  std::ofstream(f.web + "/js/big.js") << script << script;
  const HttpReply changed = httpRequest(port, "GET", "/js/big.js", "", gzip);
  EXPECT_NE(changed.header("etag"), packed.header("etag"));
  EXPECT_EQ(gunzip(changed.body), script + script);
}

// PATCH /experiments/{id}: a name, tags and a note, shown by the list, filtered on and
// exported; and the list's other filters, answered over every page by the server.
TEST(Workbench, ExperimentsAreLabelledAndTheListFiltersOnLabelsParametersAndOutcomes) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  const long a = submit(port, {{"kind", "evaluation"}, {"name", "Speed pilot"},
                               {"params", {{"controller", "A"}, {"shepherds", 2}, {"trials", 3}, {"duration", 5}}}});
  const long b = submit(port, {{"kind", "evaluation"}, {"params", {{"controller", "P"}, {"shepherds", 3}, {"trials", 3}, {"duration", 5}}}});
  const long c = submit(port, {{"kind", "sweep"}, {"params", {{"controllers", {"A", "A+P"}}, {"parameters", {{"init_region.side", {100, 200}}}},
                                                              {"trials", 1}, {"duration", 5}}}});
  for (long id : {a, b, c}) waitForEnd(port, id);
  const std::string one = "/experiments/" + std::to_string(a);

  const HttpReply labelled = httpChange(port, "PATCH", one, R"({"name": "Speed, first try", "tags": ["pilot", "m2", "pilot"], "notes": "line one\nline two"})");
  ASSERT_EQ(labelled.status, 200) << labelled.body;
  EXPECT_EQ(body(labelled)["name"], "Speed, first try");
  EXPECT_EQ(body(labelled)["tags"], json({"pilot", "m2"}));  // a repeat kept once
  EXPECT_EQ(body(httpGet(port, one))["notes"], "line one\nline two");
  // each field given replaces what it had; one not given stays
  ASSERT_EQ(httpChange(port, "PATCH", one, R"({"tags": ["pilot"]})").status, 200);
  EXPECT_EQ(body(httpGet(port, one))["name"], "Speed, first try");
  EXPECT_EQ(body(httpGet(port, one))["tags"], json({"pilot"}));

  // bad labels: a 400 naming each field, and nothing changed
  const HttpReply bad = httpChange(port, "PATCH", one, R"({"name": "", "tags": ["a,b", 3, "a;b"], "notes": 5, "colour": "red"})");
  ASSERT_EQ(bad.status, 400) << bad.body;
  std::set<std::string> pointers;
  const json refused = body(bad);
  for (const json& d : refused["error"]["details"]) pointers.insert(d["pointer"].get<std::string>());
  EXPECT_EQ(pointers, (std::set<std::string>{"/name", "/tags/0", "/tags/1", "/tags/2", "/notes", "/colour"})) << bad.body;
  EXPECT_EQ(body(httpGet(port, one))["tags"], json({"pilot"}));
  // at most 20 tags once repeats are dropped: 21 copies of one are one, 21 different ones are refused
  json copies = {{"tags", json::array()}}, different = {{"tags", json::array()}};
  for (int i = 0; i < 21; ++i) {
    copies["tags"].push_back("pilot");
    different["tags"].push_back(std::string(1, static_cast<char>('a' + i)));  // (not "t" + to_string: GCC 12's -Wrestrict false alarm)
  }
  const HttpReply same = httpChange(port, "PATCH", one, copies.dump());
  ASSERT_EQ(same.status, 200) << same.body;
  EXPECT_EQ(body(same)["tags"], json({"pilot"}));
  const HttpReply many = httpChange(port, "PATCH", one, different.dump());
  EXPECT_EQ(many.status, 400);
  EXPECT_NE(many.body.find("got 21 different ones"), std::string::npos) << many.body;
  EXPECT_EQ(httpChange(port, "PATCH", one, "{}").status, 400);
  EXPECT_EQ(httpChange(port, "PATCH", one, "not json").status, 400);
  EXPECT_EQ(httpChange(port, "PATCH", "/experiments/999", R"({"notes": "x"})").status, 404);
  // a change like any other: a browser page of another origin is refused
  EXPECT_EQ(httpChange(port, "PATCH", one, R"({"notes": "x"})", {{"Origin", "http://evil.example"}}).status, 403);
  EXPECT_EQ(httpRequest(port, "PATCH", one).status, 415);  // no Content-Type

  auto ids = [&](const std::string& query) {
    const HttpReply r = httpGet(port, "/experiments?" + query);
    EXPECT_EQ(r.status, 200) << query << " -> " << r.body;
    std::vector<long> out;
    const json list = body(r);
    for (const json& e : list["experiments"]) out.push_back(e["id"].get<long>());
    EXPECT_EQ(list["total"], static_cast<long>(out.size())) << query;
    return out;
  };
  EXPECT_EQ(ids("tag=pilot"), std::vector<long>{a});
  EXPECT_EQ(ids("tag=m2"), std::vector<long>{});
  EXPECT_EQ(ids("name=SPEED"), std::vector<long>{a});  // in any case
  EXPECT_EQ(ids("controller=P"), std::vector<long>{b});
  EXPECT_EQ(ids("controller=A%2BP"), std::vector<long>{c});  // one of a sweep's controllers
  EXPECT_EQ(ids("controller=A"), (std::vector<long>{c, a}));
  EXPECT_EQ(ids("param=shepherds:3"), (std::vector<long>{c, b}));  // the sweep's default m too
  EXPECT_EQ(ids("param=shepherds:3.0,trials:3"), std::vector<long>{b});
  EXPECT_EQ(ids("param=parameters.init_region.side:200"), std::vector<long>{c});
  EXPECT_EQ(ids("param=parameters.init_region.side:150"), std::vector<long>{});
  EXPECT_EQ(ids("min_success=0"), (std::vector<long>{c, b, a}));
  EXPECT_EQ(ids("min_success=1&kind=sweep").size() <= 1, true);
  EXPECT_EQ(ids("created_after=2000-01-01&kind=evaluation"), (std::vector<long>{b, a}));
  EXPECT_EQ(ids("created_after=2999-01-01"), std::vector<long>{});
  EXPECT_EQ(ids("created_after=2024-02-29"), (std::vector<long>{c, b, a}));  // a leap day
  // a bound named as it is (not "an integer >= 0" for 2^63 - 1), and taken as named: its
  // top, ten digits, is a page (empty), one more is refused
  EXPECT_NE(httpGet(port, "/experiments?offset=9223372036854775807").body.find("in [0, 1000000000]"), std::string::npos);
  const HttpReply top = httpGet(port, "/experiments?offset=1000000000");
  ASSERT_EQ(top.status, 200) << top.body;
  EXPECT_EQ(body(top)["offset"], 1000000000);
  EXPECT_EQ(body(top)["experiments"].size(), 0u);
  EXPECT_EQ(httpGet(port, "/experiments?offset=1000000001").status, 400);
  for (const char* wrong : {"min_success=1.5", "min_success=lots", "created_after=yesterday", "param=shepherds", "param=a%20b:1", "param=..:1", "param=world.:1", "param=.a:1",
                            "created_after=2026-13-45", "tag=",
                            // the shape of a date but no day; an empty condition; a trailing comma
                            "created_after=2026-02-30", "created_after=2026-02-29T10:00Z", "created_after=2026-04-31", "param=", "param=shepherds:3,",
                            // one tag, as PATCH takes them
                            "tag=a,", "tag=%20", "tag=a;b"}) {
    const HttpReply r = httpGet(port, std::string("/experiments?") + wrong);
    EXPECT_EQ(r.status, 400) << wrong;
    const std::string name = std::string(wrong).substr(0, std::string(wrong).find('='));
    EXPECT_NE(r.body.find("\"pointer\":\"" + name + "\""), std::string::npos) << wrong << " -> " << r.body;
  }
  // the CSV has the labels and takes the same filters
  const HttpReply csv = httpGet(port, "/experiments.csv?tag=pilot");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(countLines(csv.body), 3u) << csv.body;  // the header, and one row whose note holds a line break
  EXPECT_EQ(csv.body.find("\n" + std::to_string(b) + ","), std::string::npos);
  EXPECT_NE(csv.body.find(",pilot,\"line one\nline two\"\n"), std::string::npos) << csv.body;
}

// A queued experiment's ETA counts the work running and queued ahead of it on the pool,
// not its own estimate alone ("36 s left" behind four running ones); the list says the
// pool's pace against its calibration.
TEST(Workbench, AQueuedExperimentsEtaCountsTheWorkAheadOfIt) {
  Fixture f;
  ServerProcess server(f.db, f.web);
  const unsigned short port = server.port();
  std::vector<long> ids;
  for (int i = 0; i < 4; ++i) ids.push_back(submit(port, longSpec()));  // the pool runs four at once
  const long last = submit(port, {{"kind", "evaluation"}, {"params", {{"trials", 4}, {"duration", 5}}}});
  const json e = body(httpGet(port, "/experiments/" + std::to_string(last)));
  if (e["status"] == "queued") {
    EXPECT_TRUE(e["progress"]["eta_counts_work_ahead"].get<bool>());
    ASSERT_TRUE(e["progress"]["eta_seconds"].is_number()) << e.dump();
    // behind four long ones, sharing the workers with them once it starts
    EXPECT_GT(e["progress"]["eta_seconds"].get<double>(), 4 * e["estimate"]["wall_seconds"].get<double>()) << e["progress"];
    EXPECT_EQ(e["progress"]["ahead"], 4) << e["progress"];  // the four long ones, running or queued before it
    // its event stream's first status says the same (not its own estimate alone)
    RawConnection stream(port);
    stream.send("GET /experiments/" + std::to_string(last) + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    const std::string& got = stream.readUntil([](const std::string& r) { return r.find("event: status") != std::string::npos && r.find("\n\n", r.find("event: status")) != std::string::npos; });
    const std::size_t at = got.find("data: ", got.find("event: status"));
    ASSERT_NE(at, std::string::npos) << got;
    const json status = json::parse(got.substr(at + 6, got.find('\n', at) - at - 6));
    EXPECT_EQ(status["progress"]["ahead"], 4) << status;
    EXPECT_TRUE(status["progress"]["eta_counts_work_ahead"].get<bool>()) << status;
    EXPECT_GT(status["progress"]["eta_seconds"].get<double>(), 4 * e["estimate"]["wall_seconds"].get<double>()) << status;
  } else {
    ADD_FAILURE() << "the fifth experiment was not queued behind four long ones: " << e["status"];
  }
  // a dry run says when it would be done if submitted now: behind all five
  const json dry = body(httpPostJson(port, "/experiments?dry_run=true", R"({"kind":"evaluation","params":{"trials":4,"duration":5}})"));
  ASSERT_TRUE(dry.contains("if_submitted_now")) << dry.dump();
  EXPECT_EQ(dry["if_submitted_now"]["ahead"], 5);
  EXPECT_GT(dry["if_submitted_now"]["eta_seconds"].get<double>(), 4 * dry["estimate"]["wall_seconds"].get<double>()) << dry.dump();
  EXPECT_TRUE(dry["pool"]["slower_than_calibrated"].is_boolean());
  const json list = body(httpGet(port, "/experiments"));
  ASSERT_TRUE(list.contains("pool"));
  EXPECT_TRUE(list["pool"].contains("pace"));
  EXPECT_TRUE(list["pool"]["slower_than_calibrated"].is_boolean());
  for (const json& item : list["experiments"]) {
    if (item["id"] != last || item["status"] != "queued") continue;
    EXPECT_TRUE(item["progress"]["eta_counts_work_ahead"].get<bool>());  // the list's ETA too
    EXPECT_GT(item["progress"]["eta_seconds"].get<double>(), 4 * item["estimate"]["wall_seconds"].get<double>());
  }
  for (long id : ids) httpChange(port, "POST", "/experiments/" + std::to_string(id) + "/cancel");
  waitForEnd(port, last);
}

}  // namespace
}  // namespace herdlab::testing
