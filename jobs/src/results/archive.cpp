#include "herdlab/jobs/results/archive.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "herdlab/jobs/evolution/evolution.h"
#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/simcore/rng.h"

namespace herdlab::jobs {

using nlohmann::json;

namespace {

// Rows are arrays, in these column orders.
constexpr const char* kTrialColumns = "[cell, trial, seed, success, completion_time|null, fitness, warning|null]";
constexpr const char* kCellColumns =
    "[cell, trials, mean_success, std_success, completed, completion_q1|null, completion_median|null, "
    "completion_q3|null, mean_fitness]";

// a row of the wrong shape (as nlohmann's type errors and std::stoull's)
struct BadRow : std::exception {};

std::optional<double> optionalAt(const json& row, std::size_t i) {
  if (row.at(i).is_null()) return std::nullopt;
  return row.at(i).get<double>();
}

// Reads row `i` of array field `key` with `read`; a row of the wrong shape is one problem.
template <typename Row>
std::vector<Row> readRows(ObjectReader& r, const char* key, const char* shape,
                          const std::function<Row(const json&)>& read, Problems& problems) {
  std::vector<Row> out;
  const json* rows = r.field(key);
  if (!rows) {
    r.problem(r.pointerOf(key), "missing");
    return out;
  }
  if (!rows->is_array()) {
    r.problem(r.pointerOf(key), "must be an array, not " + jsonTypeName(*rows));
    return out;
  }
  int bad = 0;
  for (std::size_t i = 0; i < rows->size(); ++i) {
    try {
      out.push_back(read((*rows)[i]));
    } catch (const std::exception&) {
      if (++bad <= 5) problems.push_back({r.pointerOf(key) + "/" + std::to_string(i), std::string("must be ") + shape});
    }
  }
  if (bad > 5) problems.push_back({r.pointerOf(key), std::to_string(bad) + " rows have the wrong shape"});
  return out;
}

}  // namespace

json archiveToJson(Storage& storage, const ExperimentRow& e) {
  json trials = json::array();
  storage.forEachTrial(e.id, [&](const TrialRow& t) {
    trials.push_back({t.cell, t.trial, std::to_string(t.seed), t.success, orNull(t.completion_time), t.fitness,
                      orNull(t.warning)});
  });
  json cells = json::array();
  for (const CellRow& c : storage.cells(e.id)) {
    const CellStats& s = c.stats;
    cells.push_back({c.cell, s.trials, s.mean_success, s.std_success, s.completed, orNull(s.completion_q1),
                     orNull(s.completion_median), orNull(s.completion_q3), s.mean_fitness});
  }
  json generations = json::array();
  for (const GenerationRow& g : storage.generations(e.id, true)) {
    json j = generationToJson(g);
    j["state"] = g.state;
    generations.push_back(std::move(j));
  }
  json runs = json::array();
  for (const RunRow& r : storage.runs(e.id)) runs.push_back(r.outcome);
  json controller = nullptr;
  if (e.summary.is_object() && e.summary.contains("final_controller"))
    if (auto c = storage.controller(e.summary["final_controller"]["name"].get<std::string>()))
      controller = {{"name", c->name}, {"values", c->values}, {"description", c->description}};
  return {{"format", kArchiveFormat},
          {"version", kArchiveVersion},
          {"experiment",
           {{"name", e.name}, {"kind", e.kind}, {"spec", e.spec}, {"resolved", e.resolved}, {"spec_hash", e.spec_hash},
            {"status", statusName(e.status)}, {"created_at", e.created_at}, {"started_at", orNull(e.started_at)},
            {"finished_at", orNull(e.finished_at)}, {"trials_total", e.trials_total},
            {"trials_done", e.trials_done}, {"estimate", e.estimate}, {"summary", e.summary},
            {"provenance", provenanceToJson(e.provenance)}}},
          {"trials", std::move(trials)},
          {"cells", std::move(cells)},
          {"generations", std::move(generations)},
          {"runs", std::move(runs)},
          {"controller", controller}};
}

namespace {

// The fields of "experiment": what the archive says it is.
void readExperiment(ObjectReader& x, ExperimentRow& e) {
  std::string status;
  if (x.string("name", e.name))
    if (const std::string why = textProblem(e.name, kMaxTitleChars); !why.empty()) x.problem(x.pointerOf("name"), why);
  x.string("kind", e.kind);
  x.string("spec_hash", e.spec_hash);
  if (x.string("status", status) && status != "done")
    x.problem(x.pointerOf("status"), "is \"" + status + "\": only a finished (done) experiment can be imported");
  e.status = Status::kDone;
  if (x.string("created_at", e.created_at) && !parseTime(e.created_at))
    x.problem(x.pointerOf("created_at"), "must be an ISO 8601 UTC time, e.g. 2026-12-18T20:04:33.123Z");
  for (auto [key, out] : {std::pair{"started_at", &e.started_at}, std::pair{"finished_at", &e.finished_at}})
    if (const json* v = x.field(key); v && !v->is_null()) {
      if (v->is_string() && parseTime(v->get<std::string>())) *out = v->get<std::string>();
      else x.problem(x.pointerOf(key), "must be an ISO 8601 UTC time or null");
    }
  int total = 0, done = 0;
  x.integer("trials_total", total, 0);
  x.integer("trials_done", done, 0);
  e.trials_total = total;
  e.trials_done = done;
  for (auto [key, out] : {std::pair{"spec", &e.spec}, std::pair{"resolved", &e.resolved},
                          std::pair{"estimate", &e.estimate}, std::pair{"summary", &e.summary}})
    if (const json* v = x.field(key)) *out = *v;
  if (!e.estimate.is_null() && !e.estimate.is_object()) x.problem(x.pointerOf("estimate"), "must be an object or null");
  if (!e.summary.is_null() && !e.summary.is_object()) x.problem(x.pointerOf("summary"), "must be an object or null");
  if (!e.resolved.is_object()) x.problem(x.pointerOf("resolved"), "must be the resolved spec (an object)");
  // what made it; absent or null in archives from before herdlab recorded it
  if (const json* v = x.field("provenance"); v && !v->is_null()) {
    e.provenance = provenanceFromJson(*v);
    if (!e.provenance)
      x.problem(x.pointerOf("provenance"), "must be null or {herdlab_version, git_commit, box2d_version, compiler} (strings)");
  }
}

// One row of each array, in the column orders above; a row of the wrong shape throws.
TrialRow trialRow(const json& row) {
  if (!row.is_array() || row.size() != 7) throw BadRow();
  TrialRow t;
  t.cell = row.at(0).get<int>();
  t.trial = row.at(1).get<int>();
  t.seed = std::stoull(row.at(2).get<std::string>());
  t.success = row.at(3).get<double>();
  t.completion_time = optionalAt(row, 4);
  t.fitness = row.at(5).get<double>();
  if (!row.at(6).is_null()) t.warning = row.at(6).get<std::string>();
  return t;
}

CellRow cellRow(const json& row) {
  if (!row.is_array() || row.size() != 9) throw BadRow();
  CellRow c;
  c.cell = row.at(0).get<int>();
  c.stats.trials = row.at(1).get<int>();
  c.stats.mean_success = row.at(2).get<double>();
  c.stats.std_success = row.at(3).get<double>();
  c.stats.completed = row.at(4).get<int>();
  c.stats.completion_q1 = optionalAt(row, 5);
  c.stats.completion_median = optionalAt(row, 6);
  c.stats.completion_q3 = optionalAt(row, 7);
  c.stats.mean_fitness = row.at(8).get<double>();
  return c;
}

GenerationRow generationRow(const json& row) {
  if (!row.contains("state")) throw BadRow();
  return generationFromJson(row);
}

RunRow runRow(const json& row) {
  if (!row.is_object()) throw BadRow();
  return RunRow{row.at("run").get<int>(), row};
}

// The archive's fields, each of the right shape; throws ValidationError with every problem.
ExperimentArchive readArchive(const json& j, const std::string& pointer) {
  Problems problems;
  ExperimentArchive a;
  ObjectReader r(j, pointer, problems);
  if (!r.ok()) throw ValidationError(problems);
  std::string format;
  int version = 0;
  if (!r.string("format", format) || format != kArchiveFormat) {
    throw ValidationError({{r.pointerOf("format"), std::string("must be \"") + kArchiveFormat +
                                                       "\": this is not a file written by herdlab run --out"}});
  }
  if (!r.integer("version", version) || version != kArchiveVersion)
    r.problem(r.pointerOf("version"), "must be " + std::to_string(kArchiveVersion) + " (this herdlab reads version " +
                                          std::to_string(kArchiveVersion) + ")");
  r.object("experiment", [&](ObjectReader& x) { readExperiment(x, a.experiment); });
  a.trials = readRows<TrialRow>(r, "trials", kTrialColumns, trialRow, problems);
  a.cells = readRows<CellRow>(r, "cells", kCellColumns, cellRow, problems);
  a.generations = readRows<GenerationRow>(r, "generations", "a generation object", generationRow, problems);
  a.runs = readRows<RunRow>(r, "runs", "a run outcome object", runRow, problems);
  if (const json* c = r.field("controller"); c && !c->is_null()) {
    try {
      a.controller = ControllerRow{c->at("name").get<std::string>(), c->at("values").get<Controller>(), "evolved",
                                   std::nullopt, c->at("description").get<std::string>(), ""};
    } catch (const json::exception&) {
      problems.push_back({r.pointerOf("controller"), "must be null or {name, values (8 numbers), description}"});
    }
  }
  r.finish();
  if (!problems.empty()) throw ValidationError(problems);
  return a;
}

// The archive's resolved spec, parsed; its problems are the archive's.
ExperimentSpec archivedSpec(const ExperimentRow& e, const std::string& at) {
  try {
    return parseSpec(e.resolved);
  } catch (const ValidationError& v) {
    Problems problems;
    for (const Problem& p : v.problems()) problems.push_back({at + "/resolved" + p.pointer, p.problem});
    throw ValidationError(problems);
  }
}

// The experiment's own fields agree with its resolved spec.
void checkExperiment(const ExperimentRow& e, const ExperimentSpec& spec, const std::string& at, Problems& problems) {
  // the hash of the resolved spec as it was written (an archive of an older herdlab keeps
  // its resolved spec as that one wrote it, which this one reads with the same meaning)
  if (specHash(e.resolved) != e.spec_hash)
    problems.push_back({at + "/spec_hash", "does not match the resolved spec (the file was edited)"});
  if (e.kind != kindName(spec.kind)) problems.push_back({at + "/kind", std::string("must be \"") + kindName(spec.kind) + "\", the resolved spec's"});
  // (an evolution's may be fewer, if CMA-ES stopped a run early: checkRuns counts them)
  if (!spec.evolution && e.trials_total != spec.totalTrials())
    problems.push_back({at + "/trials_total", "must be " + std::to_string(spec.totalTrials()) + ", as the spec makes"});
}

// Every trial of the spec once (an evolution's: its post-evaluations, one cell per run).
void checkTrials(const ExperimentArchive& a, const ExperimentSpec& spec, const std::string& pointer, Problems& problems) {
  const int trial_cells = spec.evolution ? spec.evolution->config.runs : static_cast<int>(spec.cells.size());
  const int trials_per = spec.evolution ? spec.evolution->config.post_evaluations : spec.trials;
  std::set<std::pair<int, int>> seen;
  for (std::size_t i = 0; i < a.trials.size(); ++i) {
    const TrialRow& t = a.trials[i];
    if (t.cell < 0 || t.cell >= trial_cells || t.trial < 0 || t.trial >= trials_per || !seen.insert({t.cell, t.trial}).second) {
      problems.push_back({pointer + "/trials/" + std::to_string(i), "is not a trial of this spec, or a repeated one"});
      break;
    }
  }
  if (seen.size() != static_cast<std::size_t>(trial_cells) * static_cast<std::size_t>(trials_per))
    problems.push_back({pointer + "/trials", "holds " + std::to_string(a.trials.size()) + " trials; the spec makes " +
                                                 std::to_string(trial_cells * trials_per)});
}

// Every cell of the spec once (none for an evolution); each gets the spec's variables.
void checkCells(ExperimentArchive& a, const ExperimentSpec& spec, const std::string& pointer, Problems& problems) {
  const int cells_expected = spec.evolution ? 0 : static_cast<int>(spec.cells.size());
  std::set<int> cells_seen;
  for (CellRow& c : a.cells) {
    if (c.cell < 0 || c.cell >= cells_expected || !cells_seen.insert(c.cell).second) {
      problems.push_back({pointer + "/cells", "cell " + std::to_string(c.cell) + " is not a cell of this spec, or repeated"});
      break;
    }
    c.vars = cellVars(spec.cells[static_cast<std::size_t>(c.cell)]);
  }
  if (static_cast<int>(cells_seen.size()) != cells_expected)
    problems.push_back({pointer + "/cells", "holds " + std::to_string(a.cells.size()) + " cells; the spec makes " +
                                                std::to_string(cells_expected)});
}

// Each trial's values as a simulation gives them: its seed the one the spec derives for it
// (an evolution's: its run's post-evaluation seed), success in [0, 1], completion within
// the duration, F finite and not negative. Run after checkTrials found each trial once.
void checkTrialValues(const ExperimentArchive& a, const ExperimentSpec& spec, const std::string& pointer, Problems& problems) {
  const std::optional<EvolutionStudy> study =
      spec.evolution ? std::optional<EvolutionStudy>(std::in_place, spec.evolution->config) : std::nullopt;
  int bad = 0;
  for (std::size_t i = 0; i < a.trials.size(); ++i) {
    const TrialRow& t = a.trials[i];
    const std::uint64_t seed = study ? study->postEvaluationSeed(t.cell, t.trial)
                                     : trialSeed(spec.seed, static_cast<std::uint64_t>(t.cell), static_cast<std::uint64_t>(t.trial));
    std::string what;
    if (t.seed != seed) what = "has seed " + std::to_string(t.seed) + "; the spec gives this trial " + std::to_string(seed);
    else if (!(t.success >= 0 && t.success <= 1)) what = "has success " + json(t.success).dump() + ", outside [0, 1]";
    else if (t.completion_time && !(*t.completion_time >= 0 && *t.completion_time <= spec.duration_s))
      what = "has completion time " + json(*t.completion_time).dump() + ", outside [0, " + json(spec.duration_s).dump() + "]";
    else if (!(std::isfinite(t.fitness) && t.fitness >= 0)) what = "has fitness " + json(t.fitness).dump() + ", not a finite F >= 0";
    if (what.empty()) continue;
    if (++bad <= 5) problems.push_back({pointer + "/trials/" + std::to_string(i), what + " (the file was edited)"});
  }
  if (bad > 5) problems.push_back({pointer + "/trials", std::to_string(bad) + " trials hold values no simulation gives"});
}

// The statistics of one cell's (or run's) trials as a run computes them: in trial order,
// so bit for bit.
CellStats statsInTrialOrder(std::vector<const TrialRow*> rows) {
  std::sort(rows.begin(), rows.end(), [](const TrialRow* x, const TrialRow* y) { return x->trial < y->trial; });
  return statsOf(rows);
}

// Each cell's statistics are those of its trials, computed as a run computes them (in
// trial order, so bit for bit). Run after checkCells found each cell once.
void checkCellStats(const ExperimentArchive& a, const std::string& pointer, Problems& problems) {
  std::map<int, std::vector<const TrialRow*>> by_cell;
  for (const TrialRow& t : a.trials) by_cell[t.cell].push_back(&t);
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    const CellStats want = statsInTrialOrder(by_cell[a.cells[i].cell]), &got = a.cells[i].stats;
    const bool same = got.trials == want.trials && got.mean_success == want.mean_success && got.std_success == want.std_success &&
                      got.completed == want.completed && got.mean_fitness == want.mean_fitness &&
                      got.completion_q1 == want.completion_q1 && got.completion_median == want.completion_median &&
                      got.completion_q3 == want.completion_q3;
    if (!same) {
      problems.push_back({pointer + "/cells/" + std::to_string(i),
                          "is not the statistics of cell " + std::to_string(a.cells[i].cell) + "'s trials (the file was edited)"});
      return;  // one is enough to refuse it
    }
  }
}

// An evolution's runs once each and its final controller; nothing of the kind otherwise.
void checkRuns(const ExperimentArchive& a, const ExperimentSpec& spec, const std::string& pointer, Problems& problems) {
  if (!spec.evolution) {
    if (!a.generations.empty() || !a.runs.empty())
      problems.push_back({pointer + "/generations", "must be empty: a " + a.experiment.kind + " has no generations or runs"});
    return;
  }
  const int runs = spec.evolution->config.runs;
  std::set<int> runs_seen;
  for (const RunRow& r : a.runs)
    if (r.run >= 0 && r.run < runs) runs_seen.insert(r.run);
  if (static_cast<int>(runs_seen.size()) != runs || static_cast<int>(a.runs.size()) != runs)
    problems.push_back({pointer + "/runs", "must hold runs 0 .. " + std::to_string(runs - 1) + " once each"});
  // the trials its runs ran, as the pool counts them; archives from before a run's early
  // stop was counted hold the spec's total
  const EvolutionConfig& c = spec.evolution->config;
  long ran = 0;
  try {
    for (const RunRow& r : a.runs) {
      const int g = r.outcome.at("generations").get<int>();
      const auto chosen = r.outcome.find("chosen");
      const long reevaluated = chosen != r.outcome.end() && chosen->contains("reevaluated") ? static_cast<long>(chosen->at("reevaluated").size()) : 0;
      ran += static_cast<long>(g) * c.population * c.trials + c.meanEvaluationTrials(g) + reevaluated * c.reevaluate_trials + c.post_evaluations;
    }
  } catch (const json::exception&) {
    problems.push_back({pointer + "/runs", "each run must say its generations (and what it re-rated)"});
    return;
  }
  const long total = a.experiment.trials_total;
  if (total != ran && total != spec.totalTrials())
    problems.push_back({pointer + "/experiment/trials_total", "must be " + std::to_string(ran) + ", the trials its runs ran"});
  if (!a.controller) problems.push_back({pointer + "/controller", "missing: an evolution's final controller"});
}

// An evolution's values hold together as a run makes them: each run's generations 1 .. G
// once, its post-evaluation the statistics of its stored trials, and the controller the
// choice of the run selectFinal picks, under a name GET /controllers/{name} reaches. Run
// after checkRuns found each run once.
void checkEvolutionValues(const ExperimentArchive& a, const ExperimentSpec& spec, const std::string& pointer, Problems& problems) {
  if (!spec.evolution) {
    if (a.controller) problems.push_back({pointer + "/controller", "must be null: a " + a.experiment.kind + " evolves no controller"});
    return;
  }
  std::vector<json> runs(a.runs.size());
  for (const RunRow& r : a.runs) runs[static_cast<std::size_t>(r.run)] = r.outcome;
  try {
    std::map<int, std::set<int>> generations;
    for (const GenerationRow& g : a.generations)
      if (g.run < 0 || g.run >= static_cast<int>(runs.size()) || !generations[g.run].insert(g.generation).second) {
        problems.push_back({pointer + "/generations", "run " + std::to_string(g.run) + " generation " + std::to_string(g.generation) +
                                                          " is not a generation of this study, or a repeated one"});
        return;
      }
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const int g = runs[r].at("generations").get<int>();
      const std::set<int>& had = generations[static_cast<int>(r)];
      if (static_cast<int>(had.size()) != g || (g > 0 && (*had.begin() != 1 || *had.rbegin() != g)))
        problems.push_back({pointer + "/generations", "must hold run " + std::to_string(r) + "'s generations 1 .. " + std::to_string(g) + " once each"});
    }
    // each run's post-evaluation is its trials' statistics, computed as the run did
    std::map<int, std::vector<const TrialRow*>> by_run;
    for (const TrialRow& t : a.trials) by_run[t.cell].push_back(&t);
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const CellStats want = statsInTrialOrder(by_run[static_cast<int>(r)]);
      const json& post = runs[r].at("post_evaluation");
      const json median = orNull(want.completion_median);
      if (post.at("trials").get<int>() != want.trials || post.at("mean_fitness").get<double>() != want.mean_fitness ||
          post.at("mean_success").get<double>() != want.mean_success || post.at("std_success").get<double>() != want.std_success ||
          post.at("completed").get<int>() != want.completed || post.at("median_completion_time") != median)
        problems.push_back({pointer + "/runs/" + std::to_string(r) + "/post_evaluation",
                            "is not the statistics of run " + std::to_string(r) + "'s trials (the file was edited)"});
    }
    if (!problems.empty() || !a.controller) return;
    const std::vector<RunOutcome> outcomes = storedOutcomes(runs);
    const RunOutcome& final_run = outcomes[static_cast<std::size_t>(EvolutionStudy::selectFinal(outcomes))];
    if (a.controller->values != final_run.best)
      problems.push_back({pointer + "/controller/values", "must be the choice of run " + std::to_string(final_run.run) +
                                                              ", whose post-evaluation is the lowest (the file was edited)"});
    if (const std::string why = controllerNameProblem(a.controller->name); !why.empty())
      problems.push_back({pointer + "/controller/name", why});
  } catch (const json::exception&) {
    problems.push_back({pointer + "/runs", "each run must hold its generations, best, choice and post-evaluation as herdlab writes them"});
  }
}

}  // namespace

ExperimentArchive archiveFromJson(const json& j, const std::string& pointer) {
  ExperimentArchive a = readArchive(j, pointer);
  // the resolved spec says what the experiment is made of
  const std::string at = pointer + "/experiment";
  const ExperimentSpec spec = archivedSpec(a.experiment, at);
  Problems problems;
  checkExperiment(a.experiment, spec, at, problems);
  checkTrials(a, spec, pointer, problems);
  checkCells(a, spec, pointer, problems);
  checkRuns(a, spec, pointer, problems);
  if (!problems.empty()) throw ValidationError(problems);
  // the shape holds: now the values
  checkTrialValues(a, spec, pointer, problems);
  checkCellStats(a, pointer, problems);
  checkEvolutionValues(a, spec, pointer, problems);
  if (!problems.empty()) throw ValidationError(problems);
  a.experiment.trials_done = a.experiment.trials_total;
  return a;
}

}  // namespace herdlab::jobs
