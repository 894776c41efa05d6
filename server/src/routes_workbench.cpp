// What the dashboard's run, replay and compare pages read beyond the results:
//   GET /experiments/{id}/trials?cell=C      the committed trials (seeds as decimal strings)
//   GET /experiments/{id}/replay?cell=C&trial=I[&every=K]
//                                            that very trial again (its stored world, setup
//                                            and seed), with its frames
//   GET /compare?ids=A,B[&controllers=X,Y][&format=csv]
//                                            per cell: success with a Wilson 95 % interval,
//                                            median completion with a bootstrap 95 %
//                                            interval, a Mann-Whitney U test of completion
//                                            (jobs/results/compare.h)
// and the cells of an unfinished experiment that have some trials but no aggregate yet.
#include <map>
#include <optional>

#include "api.h"
#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/results/compare.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/results/stored.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/jobs/stats/stats.h"
#include "responses.h"

namespace herdlab::server {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {

json trialJson(const jobs::TrialRow& t) {
  json j = {{"cell", t.cell}, {"trial", t.trial}, {"seed", std::to_string(t.seed)}, {"success", t.success},
            {"completion_time", jobs::orNull(t.completion_time)}, {"fitness", t.fitness}};
  if (!t.warning.empty()) j["warning"] = t.warning;
  return j;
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

  jobs::Outcome<jobs::StoredTrial> found = jobs::storedTrial(storage_, *row, cell, index, pool_.controllerLookup());
  if (!found) return refusalResponse(found.refusal());
  TrialSetup& setup = found->setup;
  const WorldConfig& world = found->world;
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
              {"vars", found->vars},
              {"setup", {{"controller", jobs::controllerToJson(found->controller)}, {"shepherds", setup.shepherds}, {"active", setup.active},
                         {"passive", setup.passive}, {"duration", setup.duration_s}, {"seed", std::to_string(setup.seed)}}},
              {"stored", trialJson(found->stored)},
              {"outcome", {{"success", r.metrics.success}, {"completion_time", jobs::orNull(r.metrics.completion_time)}, {"fitness", r.metrics.fitness}}}};
  if (r.trajectory) out["trajectory"] = jobs::trajectoryToJson(*r.trajectory, world);
  Response answer = jsonResponse(200, out);
  answer.hold = std::move(slot);
  return answer;
}

json Api::partialCells(const jobs::ExperimentRow& row) {
  json out = json::array();
  if (row.kind == "evolution" || row.status == jobs::Status::kDone) return out;
  const std::optional<jobs::ExperimentSpec> spec = jobs::storedSpec(row, pool_.controllerLookup());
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
  const jobs::Outcome<jobs::Comparison> done = jobs::compareExperiments(
      storage_, pool_.controllerLookup(), {ids, controllers}, [&] { return c.request.abandoned && c.request.abandoned(); });
  if (!done) return refusalResponse(done.refusal());
  Response r;
  if (csv) {
    r.content_type = "text/csv; charset=utf-8";
    r.body = jobs::comparisonCsv(*done);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"compare-" + std::to_string(done->first) + "-" +
                                                      std::to_string(done->second) + ".csv\"");
  } else {
    r = jsonResponse(200, jobs::comparisonToJson(*done));
  }
  r.hold = std::move(slot);
  return r;
}

}  // namespace herdlab::server
