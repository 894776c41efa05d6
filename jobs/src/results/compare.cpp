#include "herdlab/jobs/results/compare.h"

#include <algorithm>
#include <map>
#include <set>

#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/results/csv.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/results/stored.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/jobs/stats/compare_stats.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/jobs/storage/sqlite.h"

namespace herdlab::jobs {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {

// One side of a comparison: an experiment, or one controller's cells of it.
struct Side {
  ExperimentRow row;
  std::optional<std::string> controller;
  // cells in order: their variables and their committed trials
  std::vector<std::pair<ordered_json, std::vector<TrialRow>>> cells;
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
      if (!worldField(k) || side.worlds.size() != side.cells.size()) {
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

json sampleJson(const std::vector<TrialRow>& trials) {
  const CellStats s = statsOf(trials);
  const Interval success = wilsonInterval(s.mean_success, s.trials);
  const Interval completed = wilsonInterval(s.trials ? double(s.completed) / s.trials : 0, s.trials);
  std::vector<std::optional<double>> times;
  for (const auto& t : trials) times.push_back(t.completion_time);
  const MedianInterval m = medianInterval(times);
  return {{"trials", s.trials},
          {"mean_success", s.mean_success},
          {"success_ci95", {success.low, success.high}},
          {"completed", s.completed},
          {"completed_share", s.trials ? double(s.completed) / s.trials : 0.0},
          {"completed_ci95", {completed.low, completed.high}},
          {"completion_median", orNull(m.median)},
          {"completion_median_ci95", {orNull(m.low), orNull(m.high)}}};
}

// Why an evolution cannot be compared with what `sides` pairs it with; empty if it can.
std::optional<std::string> incomparable(const std::vector<Side>& sides, bool by_controller, json& notes) {
  const bool evo0 = sides[0].row.kind == "evolution", evo1 = sides[1].row.kind == "evolution";
  if (evo0 != evo1)
    return "experiment " + std::to_string(sides[evo0 ? 0 : 1].row.id) + " is an evolution and " +
           std::to_string(sides[evo0 ? 1 : 0].row.id) + " a " + sides[evo0 ? 1 : 0].row.kind +
           ": an evolution's final controller is post-evaluated on one setup, which matches no cell of the other; "
           "compare the evolved controller by name in an evaluation instead";
  if (evo0 && by_controller) return "an evolution has one controller per run; compare two evolutions (ids=A,B) instead";
  if (sides[0].row.kind != sides[1].row.kind)
    notes.push_back("experiments of different kinds (" + sides[0].row.kind + ", " + sides[1].row.kind +
                    "): cells are matched on the variables both have");
  return std::nullopt;
}

// Reads `side`'s cells with their trials; a refusal if it cannot.
std::optional<Refusal> readSide(Storage& storage, const ControllerLookup& lookup, Side& side, json& notes,
                                const std::function<bool()>& abandoned) {
  const std::string experiment = "experiment " + std::to_string(side.row.id);
  const std::optional<ExperimentSpec> spec = storedSpec(side.row, lookup);
  if (!spec) return Refusal{Refusal::Kind::kConflict, experiment + "'s stored spec no longer resolves", {}};
  std::map<int, std::vector<TrialRow>> by_cell;
  // a page at a time, asking between pages whether anyone still waits
  bool read = false;
  try {
    read = storage.forEachTrial(side.row.id, [&](const TrialRow& t) { by_cell[t.cell].push_back(t); }, abandoned);
  } catch (const DatabaseBusy&) {
    throw;
  } catch (const SqliteError&) {
    if (storage.experiment(side.row.id)) throw;
    return Refusal{Refusal::Kind::kNotFound, experiment + " was deleted while it was compared", {}};
  }
  if (!read) return Refusal{Refusal::Kind::kStopped, "the comparison was stopped", {}};
  if (spec->evolution) {
    // the final controller's run: its post-evaluation trials
    const json& s = side.row.summary;
    if (!s.is_object() || !s.contains("final_controller")) {
      notes.push_back(experiment + " has no final controller yet");
      return std::nullopt;
    }
    const int run = s["final_controller"].value("run", 0);
    const EvolutionConfig& cfg = spec->evolution->config;
    side.cells.push_back({ordered_json{{"m", cfg.shepherds}, {"n_a", cfg.active}, {"n_p", cfg.passive}}, by_cell[run]});
    return std::nullopt;
  }
  for (const Cell& cell : spec->cells) {
    ordered_json vars = cellVars(cell);
    if (side.controller && vars.value("controller", std::string()) != *side.controller) continue;
    side.cells.push_back({std::move(vars), std::move(by_cell[cell.index])});
    side.worlds.push_back(worldToJson(cell.world));
  }
  if (side.controller && side.cells.empty())
    return Refusal{Refusal::Kind::kInvalid, experiment + " has no cell of controller '" + *side.controller + "'", "controllers"};
  return std::nullopt;
}

}  // namespace

Outcome<Comparison> compareExperiments(Storage& storage, const ControllerLookup& lookup, const CompareRequest& request,
                                       const std::function<bool()>& abandoned) {
  const bool by_controller = !request.controllers.empty();
  std::vector<Side> sides;
  for (std::size_t k = 0; k < 2; ++k) {
    const long id = request.ids.at(by_controller ? 0 : k);
    const auto row = storage.experiment(id);
    if (!row) return Refusal{Refusal::Kind::kNotFound, "no experiment " + std::to_string(id), {}};
    sides.push_back(Side{*row, by_controller ? std::optional<std::string>(request.controllers.at(k)) : std::nullopt, {}, {}});
  }

  Comparison out;
  if (std::optional<std::string> why = incomparable(sides, by_controller, out.notes)) {
    out.comparable = false;
    out.notes.push_back(*why);
  } else {
    for (Side& side : sides)
      if (std::optional<Refusal> refused = readSide(storage, lookup, side, out.notes, abandoned)) return *refused;
    out.matched_on = matchVariables(sides, out.notes);
  }

  auto keyOf = [&](const ordered_json& vars) {
    ordered_json key = ordered_json::object();
    for (const std::string& k : out.matched_on) key[k] = vars.value(k, ordered_json(nullptr));
    return key;
  };
  std::map<std::string, const std::vector<TrialRow>*> second;
  for (const auto& [vars, trials] : sides[1].cells) second.emplace(keyOf(vars).dump(), &trials);
  std::set<std::string> matched;
  std::vector<std::optional<double>> p;
  for (const auto& [vars, trials] : sides[0].cells) {
    const ordered_json key = keyOf(vars);
    auto it = second.find(key.dump());
    if (it == second.end() || !matched.insert(key.dump()).second) continue;
    if (trials.empty() || it->second->empty()) continue;
    if (abandoned && abandoned()) return Refusal{Refusal::Kind::kStopped, "the comparison was stopped", {}};
    std::vector<std::optional<double>> a, b;
    for (const auto& t : trials) a.push_back(t.completion_time);
    for (const auto& t : *it->second) b.push_back(t.completion_time);
    const MannWhitney mw = mannWhitney(a, b);
    p.push_back(mw.p);
    out.cells.push_back({{"vars", key}, {"a", sampleJson(trials)}, {"b", sampleJson(*it->second)},
                         {"mann_whitney_u", orNull(mw.u)}, {"mann_whitney_p", orNull(mw.p)}, {"mann_whitney_method", mw.method}});
  }
  const std::vector<std::optional<double>> adjusted = holmAdjust(p);
  for (std::size_t i = 0; i < adjusted.size(); ++i) out.cells[i]["mann_whitney_p_holm"] = orNull(adjusted[i]);
  if (out.comparable && out.cells.empty()) out.notes.push_back("no cell of the one matches a cell of the other with trials on both sides");

  for (const Side& s : sides)
    out.experiments.push_back({{"id", s.row.id}, {"name", s.row.name}, {"kind", s.row.kind}, {"status", statusName(s.row.status)},
                               {"controller", s.controller ? json(*s.controller) : json(nullptr)}, {"label", s.label()}});
  out.first = sides[0].row.id;
  out.second = sides[1].row.id;
  return out;
}

json comparisonToJson(const Comparison& c) {
  long tests = 0;
  for (const json& cell : c.cells) tests += cell["mann_whitney_p"].is_null() ? 0 : 1;
  return {{"experiments", c.experiments}, {"comparable", c.comparable}, {"matched_on", c.matched_on}, {"notes", c.notes},
          {"tests", tests}, {"p_adjustment", "holm"}, {"cells", c.cells}};
}

std::string comparisonCsv(const Comparison& c) {
  std::string text;
  for (const std::string& k : c.matched_on) text += k + ",";
  for (const char* s : {"a", "b"})
    for (const char* f : {"trials", "mean_success", "success_ci95_low", "success_ci95_high", "completed", "completed_ci95_low",
                          "completed_ci95_high", "completion_median", "completion_median_ci95_low", "completion_median_ci95_high"})
      text += std::string(s) + "_" + f + ",";
  text += "mann_whitney_u,mann_whitney_p,mann_whitney_method,mann_whitney_p_holm\n";
  for (const json& cell : c.cells) {
    for (const std::string& k : c.matched_on) text += csvValue(cell["vars"][k]) + ",";
    for (const char* s : {"a", "b"}) {
      const json& x = cell[s];
      for (const json& v : {x["trials"], x["mean_success"], x["success_ci95"][0], x["success_ci95"][1], x["completed"],
                            x["completed_ci95"][0], x["completed_ci95"][1], x["completion_median"],
                            x["completion_median_ci95"][0], x["completion_median_ci95"][1]})
        text += csvStatisticValue(v) + ",";
    }
    text += csvStatisticValue(cell["mann_whitney_u"]) + "," + csvStatisticValue(cell["mann_whitney_p"]) + "," +
            cell["mann_whitney_method"].get<std::string>() + "," + csvStatisticValue(cell["mann_whitney_p_holm"]) + "\n";
  }
  return text;
}

}  // namespace herdlab::jobs
