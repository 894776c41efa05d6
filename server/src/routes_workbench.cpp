// What the dashboard's run, replay and compare pages read beyond the results:
//   GET /experiments/{id}/trials?cell=C      the committed trials (seeds as decimal strings)
//   GET /experiments/{id}/replay?cell=C&trial=I[&every=K]
//                                            that very trial again (its stored world, setup
//                                            and seed), with its frames
//   GET /compare?ids=A,B[&controllers=X,Y][&format=csv]
//                                            per cell: success with a Wilson 95 % interval,
//                                            median completion with a bootstrap 95 %
//                                            interval, a Mann-Whitney U test of completion
// and the cells of an unfinished experiment that have some trials but no aggregate yet.
#include <algorithm>
#include <cctype>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "api.h"
#include "herdlab/jobs/stats/compare_stats.h"
#include "herdlab/jobs/results/csv.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/jobs/stats/stats.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {



// The resolved spec as stored (its own world, whatever today's defaults are).
std::optional<jobs::ExperimentSpec> storedSpec(const jobs::ExperimentRow& row, const jobs::ControllerLookup& lookup) {
  try {
    return jobs::parseSpec(row.resolved, lookup);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

json trialJson(const jobs::TrialRow& t) {
  json j = {{"cell", t.cell}, {"trial", t.trial}, {"seed", std::to_string(t.seed)}, {"success", t.success},
            {"completion_time", jobs::orNull(t.completion_time)}, {"fitness", t.fitness}};
  if (!t.warning.empty()) j["warning"] = t.warning;
  return j;
}


// One side of a comparison: an experiment, or one controller's cells of it.
struct Side {
  jobs::ExperimentRow row;
  std::optional<std::string> controller;
  // cells in order: their variables and their committed trials
  std::vector<std::pair<ordered_json, std::vector<jobs::TrialRow>>> cells;
  // each cell's world, as worldToJson gives it (none for an evolution's)
  std::vector<json> worlds;
  std::string label() const {
    return row.name + " (#" + std::to_string(row.id) + ")" + (controller ? " · " + *controller : "");
  }
};

// The variables two sides' cells are matched on: those both have, the controller left out
// when each side has one. A world field that only one side varies (a sweep over
// init_region.side beside one that keeps it at 300) is read from the other side's worlds,
// so cells are paired only where their setups agree; a variable that cannot be (another
// kind's) is left out of the match, and `notes` says so.
std::vector<std::string> matchVariables(std::vector<Side>& sides, json& notes) {
  std::vector<std::string> on;
  if (sides[0].cells.empty() || sides[1].cells.empty()) return on;
  auto controllersOf = [](const Side& s) {
    std::set<std::string> names;
    for (const auto& [vars, trials] : s.cells) names.insert(vars.value("controller", std::string()));
    return names.size();
  };
  const bool drop_controller = controllersOf(sides[0]) == 1 && controllersOf(sides[1]) == 1;
  std::vector<std::string> keys;  // both sides' variables, the first side's order first
  for (const Side& side : sides)
    for (auto it = side.cells.front().first.begin(); it != side.cells.front().first.end(); ++it)
      if (std::find(keys.begin(), keys.end(), it.key()) == keys.end()) keys.push_back(it.key());
  for (const std::string& k : keys) {
    if (drop_controller && k == "controller") continue;
    bool everywhere = true;
    for (Side& side : sides) {
      if (side.cells.front().first.contains(k)) continue;
      if (!jobs::worldField(k) || side.worlds.size() != side.cells.size()) {
        everywhere = false;
        continue;
      }
      std::string path = k;  // "init_region.side" -> "/init_region/side"
      std::replace(path.begin(), path.end(), '.', '/');
      path.insert(path.begin(), '/');
      const json::json_pointer at(path);
      for (std::size_t i = 0; i < side.cells.size(); ++i)
        side.cells[i].first[k] = side.worlds[i].contains(at) ? ordered_json(side.worlds[i].at(at)) : ordered_json(nullptr);
    }
    if (everywhere) on.push_back(k);
    else notes.push_back("cells are matched without '" + k + "', which only one of them has");
  }
  return on;
}

json sampleJson(const std::vector<jobs::TrialRow>& trials) {
  const jobs::CellStats s = jobs::statsOf(trials);
  const jobs::Interval success = jobs::wilsonInterval(s.mean_success, s.trials);
  const jobs::Interval completed = jobs::wilsonInterval(s.trials ? double(s.completed) / s.trials : 0, s.trials);
  std::vector<std::optional<double>> times;
  for (const auto& t : trials) times.push_back(t.completion_time);
  const jobs::MedianInterval m = jobs::bootstrapMedian(times);
  return {{"trials", s.trials},
          {"mean_success", s.mean_success},
          {"success_ci95", {success.low, success.high}},
          {"completed", s.completed},
          {"completed_share", s.trials ? double(s.completed) / s.trials : 0.0},
          {"completed_ci95", {completed.low, completed.high}},
          {"completion_median", jobs::orNull(m.median)},
          {"completion_median_ci95", {jobs::orNull(m.low), jobs::orNull(m.high)}}};
}



}  // namespace

Response Api::experimentTrials(const Call& c) {
  const auto row = storage_.experiment(c.id);
  if (!row) return errorResponse(404, "no experiment " + std::to_string(c.id));
  if (auto bad = c.badQuery()) return *bad;
  jobs::Problems problems;
  std::optional<int> cell;
  if (auto v = c.integer("cell")) cell = static_cast<int>(*v);
  const long limit = c.integer("limit").value_or(kTrialsPageDefault);
  // the cursor is the position "CELL.TRIAL" of the last trial of the page before
  std::optional<std::pair<int, int>> after;
  if (auto cursor = c.text("cursor")) {
    const std::string& v = *cursor;
    const std::size_t dot = v.find('.');
    const auto cell_at = dot == std::string::npos ? std::nullopt : parseQueryInt(v.substr(0, dot), 0, 100000000);
    const auto trial_at = dot == std::string::npos ? std::nullopt : parseQueryInt(v.substr(dot + 1), 0, 100000000);
    if (!cell_at || !trial_at) problems.push_back({"cursor", "must be the next_cursor of the page before (CELL.TRIAL)"});
    else after = {static_cast<int>(*cell_at), static_cast<int>(*trial_at)};
  }
  if (!problems.empty()) return errorResponse(400, "invalid query", problems);
  std::vector<jobs::TrialRow> page = storage_.trialsPage(c.id, cell, after, static_cast<int>(limit) + 1);
  json next = nullptr;
  if (page.size() > static_cast<std::size_t>(limit)) {
    page.resize(static_cast<std::size_t>(limit));
    next = std::to_string(page.back().cell) + "." + std::to_string(page.back().trial);
  }
  json trials = json::array();
  for (const jobs::TrialRow& t : page) trials.push_back(trialJson(t));
  return jsonResponse(200, {{"experiment_id", c.id}, {"trials", trials}, {"limit", limit}, {"next_cursor", next}});
}

Response Api::replayTrial(const Call& c) {
  const auto row = storage_.experiment(c.id);
  if (!row) return errorResponse(404, "no experiment " + std::to_string(c.id));
  if (auto bad = c.badQuery()) return *bad;
  jobs::Problems problems;
  const std::optional<long> given_cell = c.integer("cell"), given_trial = c.integer("trial");
  if (!given_cell) problems.push_back({"cell", "is required: an integer >= 0 (a cell index, or for an evolution a run)"});
  if (!given_trial) problems.push_back({"trial", "is required: an integer >= 0 (the trial's index in its cell)"});
  if (!problems.empty()) return errorResponse(400, "invalid query", problems);
  const int cell = static_cast<int>(*given_cell), index = static_cast<int>(*given_trial);
  const bool every_given = c.integer("every").has_value();
  int every = static_cast<int>(c.integer("every").value_or(1));

  const std::optional<jobs::TrialRow> stored = storage_.trial(c.id, cell, index);
  if (!stored)
    return errorResponse(404, "experiment " + std::to_string(c.id) + " has no stored trial " + std::to_string(index) + " in " +
                                  (row->kind == "evolution" ? "run " : "cell ") + std::to_string(cell));
  const std::optional<jobs::ExperimentSpec> spec = storedSpec(*row, pool_.controllerLookup());
  if (!spec) return errorResponse(409, "experiment " + std::to_string(c.id) + "'s stored spec no longer resolves (a controller it names is gone)");

  TrialSetup setup;
  WorldConfig world;
  ordered_json vars = ordered_json::object();
  jobs::ControllerRef controller;
  if (spec->evolution) {
    // a post-evaluation trial of run `cell`: the controller that run chose for it (its best,
    // the final mean or the best re-rated, by `selection`), in the evolution's scenario
    const jobs::EvolutionConfig& cfg = spec->evolution->config;
    bool found = false;
    for (const jobs::RunRow& r : storage_.runs(c.id))
      if (r.run == cell) {
        controller.name = "run " + std::to_string(cell) + " " + jobs::selectionName(cfg.selection);
        controller.values = jobs::chosenController(r.outcome);
        found = true;
      }
    if (!found) return errorResponse(404, "experiment " + std::to_string(c.id) + " has no finished run " + std::to_string(cell));
    world = cfg.world;
    setup.shepherds = cfg.shepherds;
    setup.active = cfg.active;
    setup.passive = cfg.passive;
    setup.duration_s = cfg.duration_s;
    vars = {{"run", cell}, {"m", cfg.shepherds}, {"n_a", cfg.active}, {"n_p", cfg.passive}};
  } else {
    if (cell >= static_cast<int>(spec->cells.size())) return errorResponse(404, "experiment " + std::to_string(c.id) + " has no cell " + std::to_string(cell));
    const jobs::Cell& k = spec->cells[static_cast<std::size_t>(cell)];
    controller = k.controller;
    world = k.world;
    setup.shepherds = k.shepherds;
    setup.active = k.active;
    setup.passive = k.passive;
    setup.duration_s = spec->duration_s;
    vars = jobs::cellVars(k);
  }
  setup.controller = controller.values;
  setup.seed = stored->seed;
  const double bodies = setup.shepherds + setup.active + setup.passive;
  if (setup.duration_s * bodies > kMaxTrialBodySeconds)
    return errorResponse(400, "invalid query", {{"trial", "this trial simulates " + std::to_string(static_cast<long>(setup.duration_s * bodies)) +
                                                              " body-seconds, more than a synchronous replay may (" +
                                                              std::to_string(static_cast<long>(kMaxTrialBodySeconds)) + ")"}});
  // the answer stays bounded: without `every`, frames as often as that bound allows
  const int least = smallestEvery(setup.duration_s, world.control_dt_s, static_cast<int>(bodies));
  if (every_given && every < least)
    return errorResponse(400, "invalid query", {{"every", "must be at least " + std::to_string(least) + " for this trial's " +
                                                              std::to_string(static_cast<long>(bodies)) + " bodies: a replay has at most " +
                                                              std::to_string(kMaxTrajectoryPoints) + " body-frames"}});
  every = std::max(every, least);
  setup.trajectory_every = every;
  std::vector<TrialResult> results;
  std::shared_ptr<void> slot;
  if (auto refused = runOnWorkers(c, world, {setup}, results, slot)) return *refused;
  const TrialResult& r = results.at(0);
  json out = {{"experiment_id", c.id},
              {"kind", row->kind},
              {"cell", cell},
              {"trial", index},
              {"vars", vars},
              {"setup", {{"controller", jobs::controllerToJson(controller)}, {"shepherds", setup.shepherds}, {"active", setup.active},
                         {"passive", setup.passive}, {"duration", setup.duration_s}, {"seed", std::to_string(setup.seed)}}},
              {"stored", trialJson(*stored)},
              {"outcome", {{"success", r.metrics.success}, {"completion_time", jobs::orNull(r.metrics.completion_time)}, {"fitness", r.metrics.fitness}}}};
  if (r.trajectory) out["trajectory"] = jobs::trajectoryToJson(*r.trajectory, world);
  Response answer = jsonResponse(200, out);
  answer.hold = std::move(slot);
  return answer;
}

json Api::partialCells(const jobs::ExperimentRow& row) {
  json out = json::array();
  if (row.kind == "evolution" || row.status == jobs::Status::kDone) return out;
  const std::optional<jobs::ExperimentSpec> spec = storedSpec(row, pool_.controllerLookup());
  if (!spec) return out;
  // only the trials of cells without an aggregate: a poll of a running experiment reads its
  // cells in flight, not every trial stored
  std::map<int, std::vector<jobs::TrialRow>> by_cell;
  for (const jobs::TrialRow& t : storage_.trialsOfUnfinishedCells(row.id)) by_cell[t.cell].push_back(t);
  for (const auto& [cell, trials] : by_cell) {
    if (cell < 0 || cell >= static_cast<int>(spec->cells.size())) continue;
    const jobs::CellStats s = jobs::statsOf(trials);
    json partial = {{"cell", cell}, {"vars", jobs::cellVars(spec->cells[static_cast<std::size_t>(cell)])}};
    partial.update(jobs::cellStatsToJson(s));
    partial["of"] = spec->trials;
    partial["partial"] = true;
    out.push_back(std::move(partial));
  }
  return out;
}

Response Api::compare(const Call& c) {
  jobs::Problems problems;
  std::vector<long> ids;
  if (const auto given = c.text("ids"); !given) {
    problems.push_back({"ids", "is required: two experiment ids separated by a comma (e.g. ids=1,2), or one with controllers=X,Y"});
  } else {
    ids = experimentIds(*given, problems);
  }
  std::vector<std::string> controllers;
  if (const auto given = c.text("controllers")) controllers = splitList(*given);
  const bool csv = c.text("format") == "csv";
  if (problems.empty()) {
    if (controllers.empty() && ids.size() != 2)
      problems.push_back({"ids", "must name exactly two experiments (got " + std::to_string(ids.size()) + "); or one with controllers=X,Y"});
    if (!controllers.empty() && (ids.size() != 1 || controllers.size() != 2 || controllers[0].empty() || controllers[1].empty()))
      problems.push_back({"controllers", "must name two controllers of the one experiment in ids (e.g. ids=3&controllers=A,P)"});
  }
  if (!problems.empty()) return errorResponse(400, "invalid query", problems);

  // it reads every trial of both experiments: one of the heavy requests, and it stops as
  // soon as its client goes or the server stops
  std::shared_ptr<void> slot = heavySlot();
  if (!slot) return heavyRefused();
  const auto abandoned = [&] { return c.request.abandoned && c.request.abandoned(); };
  const Response stopped = unavailable("the comparison was stopped: the server is stopping", 1);

  std::vector<Side> sides;
  for (std::size_t k = 0; k < 2; ++k) {
    const long id = ids[controllers.empty() ? k : 0];
    const auto row = storage_.experiment(id);
    if (!row) return errorResponse(404, "no experiment " + std::to_string(id));
    Side side{*row, controllers.empty() ? std::nullopt : std::optional<std::string>(controllers[k]), {}, {}};
    sides.push_back(std::move(side));
  }

  json notes = json::array();
  const bool evo0 = sides[0].row.kind == "evolution", evo1 = sides[1].row.kind == "evolution";
  bool comparable = true;
  if (evo0 != evo1) {
    comparable = false;
    notes.push_back("experiment " + std::to_string(sides[evo0 ? 0 : 1].row.id) + " is an evolution and " + std::to_string(sides[evo0 ? 1 : 0].row.id) +
                    " a " + sides[evo0 ? 1 : 0].row.kind +
                    ": an evolution's final controller is post-evaluated on one setup, which matches no cell of the other; "
                    "compare the evolved controller by name in an evaluation instead");
  } else if (evo0 && !controllers.empty()) {
    comparable = false;
    notes.push_back("an evolution has one controller per run; compare two evolutions (ids=A,B) instead");
  } else if (sides[0].row.kind != sides[1].row.kind) {
    notes.push_back("experiments of different kinds (" + sides[0].row.kind + ", " + sides[1].row.kind +
                    "): cells are matched on the variables both have");
  }

  // each side's cells, with their trials
  if (comparable) {
    for (Side& side : sides) {
      const std::optional<jobs::ExperimentSpec> spec = storedSpec(side.row, pool_.controllerLookup());
      if (!spec) return errorResponse(409, "experiment " + std::to_string(side.row.id) + "'s stored spec no longer resolves");
      std::map<int, std::vector<jobs::TrialRow>> by_cell;
      // a page at a time, asking between pages whether anyone still waits
      bool read = false;
      try {
        read = storage_.forEachTrial(side.row.id, [&](const jobs::TrialRow& t) { by_cell[t.cell].push_back(t); }, abandoned);
      } catch (const jobs::DatabaseBusy&) {
        throw;  // a 503, as for any busy read
      } catch (const jobs::SqliteError&) {
        if (storage_.experiment(side.row.id)) throw;
        return errorResponse(404, "experiment " + std::to_string(side.row.id) + " was deleted while it was compared");
      }
      if (!read) return stopped;
      if (spec->evolution) {
        // the final controller's run: its post-evaluation trials
        const json& s = side.row.summary;
        if (!s.is_object() || !s.contains("final_controller")) {
          notes.push_back("experiment " + std::to_string(side.row.id) + " has no final controller yet");
          continue;
        }
        const int run = s["final_controller"].value("run", 0);
        const jobs::EvolutionConfig& cfg = spec->evolution->config;
        side.cells.push_back({ordered_json{{"m", cfg.shepherds}, {"n_a", cfg.active}, {"n_p", cfg.passive}}, by_cell[run]});
        continue;
      }
      for (const jobs::Cell& cell : spec->cells) {
        ordered_json vars = jobs::cellVars(cell);
        if (side.controller && vars.value("controller", std::string()) != *side.controller) continue;
        side.cells.push_back({std::move(vars), by_cell[cell.index]});
        side.worlds.push_back(jobs::worldToJson(cell.world));
      }
      if (side.controller && side.cells.empty())
        return errorResponse(400, "invalid query", {{"controllers", "experiment " + std::to_string(side.row.id) + " has no cell of controller '" + *side.controller + "'"}});
    }
  }

  const std::vector<std::string> on = comparable ? matchVariables(sides, notes) : std::vector<std::string>{};
  auto keyOf = [&](const ordered_json& vars) {
    ordered_json key = ordered_json::object();
    for (const std::string& k : on) key[k] = vars.value(k, ordered_json(nullptr));
    return key;
  };
  std::map<std::string, const std::vector<jobs::TrialRow>*> second;
  for (const auto& [vars, trials] : sides[1].cells) second.emplace(keyOf(vars).dump(), &trials);
  json cells = json::array();
  std::set<std::string> matched;
  for (const auto& [vars, trials] : sides[0].cells) {
    const ordered_json key = keyOf(vars);
    auto it = second.find(key.dump());
    if (it == second.end() || !matched.insert(key.dump()).second) continue;
    if (trials.empty() || it->second->empty()) continue;
    if (abandoned()) return stopped;
    std::vector<std::optional<double>> a, b;
    for (const auto& t : trials) a.push_back(t.completion_time);
    for (const auto& t : *it->second) b.push_back(t.completion_time);
    const jobs::MannWhitney mw = jobs::mannWhitney(a, b);
    cells.push_back({{"vars", key}, {"a", sampleJson(trials)}, {"b", sampleJson(*it->second)},
                     {"mann_whitney_u", jobs::orNull(mw.u)}, {"mann_whitney_p", jobs::orNull(mw.p)}, {"mann_whitney_method", mw.method}});
  }
  if (comparable && cells.empty()) notes.push_back("no cell of the one matches a cell of the other with trials on both sides");

  if (csv) {
    std::string text;
    for (const std::string& k : on) text += k + ",";
    for (const char* s : {"a", "b"})
      for (const char* f : {"trials", "mean_success", "success_ci95_low", "success_ci95_high", "completed", "completed_ci95_low",
                            "completed_ci95_high", "completion_median", "completion_median_ci95_low", "completion_median_ci95_high"})
        text += std::string(s) + "_" + f + ",";
    text += "mann_whitney_u,mann_whitney_p,mann_whitney_method\n";
    for (const json& cell : cells) {
      for (const std::string& k : on) {
        const json& v = cell["vars"][k];
        text += jobs::csvValue(v) + ",";
      }
      for (const char* s : {"a", "b"}) {
        const json& x = cell[s];
        for (const json& v : {x["trials"], x["mean_success"], x["success_ci95"][0], x["success_ci95"][1], x["completed"],
                              x["completed_ci95"][0], x["completed_ci95"][1], x["completion_median"],
                              x["completion_median_ci95"][0], x["completion_median_ci95"][1]})
          text += jobs::csvValue(v) + ",";
      }
      text += jobs::csvValue(cell["mann_whitney_u"]) + "," + jobs::csvValue(cell["mann_whitney_p"]) + "," + cell["mann_whitney_method"].get<std::string>() + "\n";
    }
    Response r;
    r.content_type = "text/csv; charset=utf-8";
    r.body = std::move(text);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"compare-" + std::to_string(sides[0].row.id) + "-" +
                                                      std::to_string(sides[1].row.id) + ".csv\"");
    r.hold = std::move(slot);
    return r;
  }
  json experiments = json::array();
  for (const Side& s : sides)
    experiments.push_back({{"id", s.row.id}, {"name", s.row.name}, {"kind", s.row.kind}, {"status", jobs::statusName(s.row.status)},
                           {"controller", s.controller ? json(*s.controller) : json(nullptr)}, {"label", s.label()}});
  Response r = jsonResponse(200, {{"experiments", experiments}, {"comparable", comparable}, {"matched_on", on}, {"notes", notes},
                                  {"cells", cells}});
  r.hold = std::move(slot);
  return r;
}

}  // namespace herdlab::server
