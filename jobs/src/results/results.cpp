#include "herdlab/jobs/results/results.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <map>
#include <sstream>

#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/results/csv.h"

namespace herdlab::jobs {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

std::string opt(const std::optional<double>& x) { return x ? csvNumber(*x) : ""; }
std::string optStatistic(const std::optional<double>& x) { return x ? csvStatistic(*x) : ""; }

const std::vector<std::string> kBaseColumns = {"controller", "scenario", "m", "n_a", "n_p"};

void writeVarsHeader(std::ostream& out, const ExperimentSpec& spec) {
  for (const auto& c : kBaseColumns) out << ',' << c;
  for (const auto& c : spec.var_columns) out << ',' << c;
}

void writeVars(std::ostream& out, const ojson& vars, const ExperimentSpec& spec) {
  for (const auto& c : kBaseColumns) out << ',' << csvValue(vars.value(c, ojson()));
  for (const auto& c : spec.var_columns) out << ',' << csvValue(vars.value(c, ojson()));
}

}  // namespace

std::string controllerLabel(const ControllerRef& c) {
  if (!c.name.empty()) return c.name;
  std::string s;
  for (std::size_t k = 0; k < 8; ++k) {
    if (k) s += ';';
    s += csvNumber(c.values[k]);
  }
  return s;
}

ojson cellVars(const Cell& cell) {
  ojson v = ojson::object();
  v["controller"] = controllerLabel(cell.controller);
  v["scenario"] = cell.scenario.empty() ? ojson(nullptr) : ojson(cell.scenario);
  v["m"] = cell.shepherds;
  v["n_a"] = cell.active;
  v["n_p"] = cell.passive;
  for (auto it = cell.vars.begin(); it != cell.vars.end(); ++it) v[it.key()] = it.value();
  return v;
}

void writeTrialsCsv(Storage& storage, const ExperimentRow& e, const ExperimentSpec& spec, std::ostream& out) {
  if (spec.evolution) {
    const EvolutionConfig& c = spec.evolution->config;
    out << "experiment_id,kind,run,m,n_a,n_p,trial,seed,success,completion_time,fitness\n";
    storage.forEachTrial(e.id, [&](const TrialRow& t) {
      out << e.id << ',' << e.kind << ',' << t.cell << ',' << c.shepherds << ',' << c.active << ',' << c.passive << ','
          << t.trial << ',' << t.seed << ',' << csvNumber(t.success) << ',' << opt(t.completion_time) << ','
          << csvNumber(t.fitness) << '\n';
    });
    return;
  }
  out << "experiment_id,kind,cell";
  writeVarsHeader(out, spec);
  out << ",trial,seed,success,completion_time,fitness\n";
  std::vector<ojson> vars;
  vars.reserve(spec.cells.size());
  for (const Cell& c : spec.cells) vars.push_back(cellVars(c));
  storage.forEachTrial(e.id, [&](const TrialRow& t) {
    out << e.id << ',' << e.kind << ',' << t.cell;
    writeVars(out, vars.at(t.cell), spec);
    out << ',' << t.trial << ',' << t.seed << ',' << csvNumber(t.success) << ',' << opt(t.completion_time) << ','
        << csvNumber(t.fitness) << '\n';
  });
}

void writeCellsCsv(Storage& storage, const ExperimentRow& e, const ExperimentSpec& spec, std::ostream& out) {
  out << "experiment_id,kind,cell";
  writeVarsHeader(out, spec);
  out << ",trials,mean_success,std_success,completed,completion_q1,completion_median,completion_q3,mean_fitness\n";
  for (const CellRow& c : storage.cells(e.id)) {
    out << e.id << ',' << e.kind << ',' << c.cell;
    writeVars(out, c.vars, spec);
    const CellStats& s = c.stats;
    out << ',' << s.trials << ',' << csvStatistic(s.mean_success) << ',' << csvStatistic(s.std_success) << ',' << s.completed
        << ',' << optStatistic(s.completion_q1) << ',' << optStatistic(s.completion_median) << ','
        << optStatistic(s.completion_q3) << ',' << csvStatistic(s.mean_fitness) << '\n';
  }
}

void writeGenerationsCsv(Storage& storage, const ExperimentRow& e, std::ostream& out) {
  out << "experiment_id,run,generation,generation_best,generation_median,generation_mean,sigma,best_so_far_fitness";
  for (const char* prefix : {"best_so_far_v", "mean_v"})
    for (int k = 0; k < 8; ++k) out << ',' << prefix << k;
  out << ",mean_eval_trials,mean_eval_fitness,mean_eval_success\n";
  for (const GenerationRow& g : storage.generations(e.id)) {
    out << e.id << ',' << g.run << ',' << g.generation << ',' << csvNumber(g.best) << ',' << csvNumber(g.median)
        << ',' << csvNumber(g.mean) << ',' << csvNumber(g.sigma) << ',' << csvNumber(g.best_so_far_fitness);
    for (double v : g.best_so_far) out << ',' << csvNumber(v);
    for (int k = 0; k < 8; ++k) out << ',' << (g.mean_values ? csvNumber((*g.mean_values)[static_cast<std::size_t>(k)]) : "");
    if (const auto& m = g.mean_evaluation)
      out << ',' << m->trials << ',' << csvNumber(m->mean_fitness) << ',' << csvNumber(m->mean_success);
    else
      out << ",,,";
    out << '\n';
  }
}

json generationToJson(const GenerationRow& g) {
  json j = {{"run", g.run},   {"generation", g.generation}, {"best", g.best},
            {"median", g.median}, {"mean", g.mean},         {"sigma", g.sigma},
            {"best_so_far", g.best_so_far}, {"best_so_far_fitness", g.best_so_far_fitness}};
  j["mean_values"] = g.mean_values ? json(*g.mean_values) : json(nullptr);
  j["mean_evaluation"] = nullptr;
  if (const auto& m = g.mean_evaluation)
    j["mean_evaluation"] = {{"trials", m->trials}, {"mean_fitness", m->mean_fitness}, {"mean_success", m->mean_success}};
  return j;
}

GenerationRow generationFromJson(const json& j) {
  GenerationRow g;
  g.run = j.at("run").get<int>();
  g.generation = j.at("generation").get<int>();
  g.best = j.at("best").get<double>();
  g.median = j.at("median").get<double>();
  g.mean = j.at("mean").get<double>();
  g.sigma = j.at("sigma").get<double>();
  g.best_so_far = j.at("best_so_far").get<Controller>();
  g.best_so_far_fitness = j.at("best_so_far_fitness").get<double>();
  // archives from before the learning curve have neither
  if (const auto v = j.find("mean_values"); v != j.end() && !v->is_null()) g.mean_values = v->get<Controller>();
  if (const auto m = j.find("mean_evaluation"); m != j.end() && !m->is_null())
    g.mean_evaluation = MeanEvaluation{m->at("trials").get<int>(), m->at("mean_fitness").get<double>(),
                                       m->at("mean_success").get<double>()};
  if (const auto st = j.find("state"); st != j.end()) g.state = *st;
  return g;
}

std::optional<double> parseTime(const std::string& iso) {
  std::tm tm{};
  const char* rest = strptime(iso.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (!rest) return std::nullopt;
  double frac = 0;
  if (*rest == '.') frac = std::atof(rest);
  return static_cast<double>(timegm(&tm)) + frac;
}

std::optional<double> etaSeconds(const ExperimentRow& e, std::optional<double> now) {
  if (e.status == Status::kDone) return 0.0;
  if (isFinal(e.status)) return std::nullopt;
  const double left = static_cast<double>(e.trials_total - e.trials_done);
  // from the throughput since this process took it up, once there is some (time spent
  // stopped before a restart does not count); before that, the estimate
  const bool resumed = !e.resumed_at.empty();
  const auto since = parseTime(resumed ? e.resumed_at : e.started_at);
  const long done_since = e.trials_done - (resumed ? e.resumed_done : 0);
  if (since && done_since > 0) {
    if (!now) now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    return std::max(0.0, (*now - *since) * left / static_cast<double>(done_since));
  }
  if (e.estimate.is_object() && e.estimate.contains("wall_seconds") && e.trials_total > 0)
    return e.estimate["wall_seconds"].get<double>() * left / static_cast<double>(e.trials_total);
  return std::nullopt;
}

std::optional<double> estimateError(const ExperimentRow& e) {
  if (e.status != Status::kDone || !e.wall_seconds || *e.wall_seconds <= 0 || !e.estimate.is_object()) return std::nullopt;
  const auto it = e.estimate.find("wall_seconds");
  if (it == e.estimate.end() || !it->is_number()) return std::nullopt;
  return it->get<double>() / *e.wall_seconds - 1.0;
}

json experimentToJson(const ExperimentRow& e) {
  const std::optional<double> eta = etaSeconds(e);
  json j = {
      {"id", e.id},
      {"name", e.name},
      {"kind", e.kind},
      {"status", statusName(e.status)},
      {"status_stored", e.status_stored},
      {"progress", {{"done", e.trials_done}, {"total", e.trials_total}, {"eta_seconds", orNull(eta)}}},
      {"created_at", e.created_at},
      {"started_at", orNull(e.started_at)},
      {"finished_at", orNull(e.finished_at)},
      {"error", orNull(e.error)},
      {"estimate", e.estimate},
      {"wall_seconds", orNull(e.wall_seconds)},
      {"estimate_error", orNull(estimateError(e))},
      {"summary", e.summary},
      {"provenance", provenanceToJson(e.provenance)},
  };
  j["trials_stored"] = e.stored_trials;
  j["mean_success"] = orNull(e.mean_success);
  j["completed_share"] = orNull(e.completed_share);
  j["median_completion_time"] = orNull(e.median_completion_time);
  j["best_fitness"] = orNull(e.best_fitness);
  const ojson key = keyParams(e.kind, e.resolved);  // in the order people read them
  j["key_params"] = key;
  j["key_params_text"] = keyParamsText(key);
  j["tags"] = e.tags;
  j["notes"] = e.notes;
  return j;
}

namespace {
// a controller of a resolved spec by its name (an inline one: "custom")
ojson controllerName(const json& c) {
  if (c.is_string()) return c.get<std::string>();
  if (c.is_object() && c.contains("name") && c["name"].is_string()) return c["name"].get<std::string>();
  return "custom";
}

// a number for people: 1500, not 1500.0
std::string numberText(double x) {
  return x == std::floor(x) && std::fabs(x) < 1e15 ? std::to_string(static_cast<long long>(x)) : csvNumber(x);
}

std::string valueText(const ojson& x) {
  if (x.is_string()) return x.get<std::string>();
  if (x.is_number()) return numberText(x.get<double>());
  return x.dump();
}

// "0, 5, 10" for up to three values, "0–10 (11 values)" for more
std::string listText(const ojson& v) {
  if (!v.is_array()) return valueText(v);
  auto one = valueText;
  if (v.empty()) return "none";
  std::string out;
  if (v.size() <= 3) {
    for (const ojson& x : v) {
      if (!out.empty()) out += ", ";
      out += one(x);
    }
    return out;
  }
  out = one(v.front());
  out += "–";
  out += one(v.back());
  out += " (";
  out += std::to_string(v.size());
  out += " values)";
  return out;
}
}  // namespace

ojson keyParams(const std::string& kind, const json& resolved) {
  ojson k = ojson::object();
  if (!resolved.is_object() || !resolved.contains("params") || !resolved["params"].is_object()) return k;
  const json& p = resolved["params"];
  auto copy = [&](const char* from, const char* to) {
    if (p.contains(from)) k[to] = ojson(p[from]);
  };
  copy("trials", "trials");
  copy("duration", "duration");
  if (p.contains("controllers") && p["controllers"].is_array()) {
    ojson names = ojson::array();
    for (const json& c : p["controllers"]) names.push_back(controllerName(c));
    k["controllers"] = names;
  }
  if (p.contains("controller")) k["controller"] = controllerName(p["controller"]);
  copy("scenario", "scenario");
  copy("scenarios", "scenarios");
  copy("shepherds", "m");
  copy("elements", "n");
  copy("active", "n_a");
  copy("passive", "n_p");
  copy("active_counts", "n_a");
  copy("active_speeds", "active_speed");
  if (kind == "noise") {
    if (p.contains("conditions") && p["conditions"].is_array()) k["conditions"] = p["conditions"].size();
    copy("levels", "p");
  }
  if (kind == "sweep" && p.contains("parameters") && p["parameters"].is_object()) {
    ojson swept = ojson::object();
    for (auto it = p["parameters"].begin(); it != p["parameters"].end(); ++it) swept[it.key()] = ojson(it.value());
    k["parameters"] = swept;
  }
  if (kind == "evolution") {
    copy("generations", "generations");
    copy("population", "population");
    copy("runs", "runs");
  }
  return k;
}

std::string keyParamsText(const ojson& k) {
  std::string out;
  auto add = [&](const std::string& part) {
    if (!out.empty()) out += " · ";
    out += part;
  };
  if (k.contains("trials") && k.contains("duration")) {
    std::string t = k["trials"].dump();
    t += " × ";
    t += numberText(k["duration"].get<double>());
    t += " s";
    add(t);
  }
  for (auto it = k.begin(); it != k.end(); ++it) {
    const std::string& key = it.key();
    if (key == "trials" || key == "duration") continue;
    if (key == "controllers" || key == "controller" || key == "scenario" || key == "scenarios") {
      add(listText(it.value()));
    } else if (key == "parameters") {
      for (auto p = it.value().begin(); p != it.value().end(); ++p) {
        std::string part = p.key();
        part += " ";
        part += listText(p.value());
        add(part);
      }
    } else {
      std::string part = key == "population" ? "λ" : key;
      part += " ";
      part += listText(it.value());
      add(part);
    }
  }
  return out;
}

void writeExperimentsCsv(const std::vector<ExperimentRow>& rows, std::ostream& out, const std::map<long, double>* queued_etas) {
  // wall_*: time on the clock that the experiment ran (or is estimated to run); trial_*:
  // simulated seconds of one trial
  out << "id,name,kind,status,created_at,started_at,finished_at,wall_seconds,wall_estimate_seconds,wall_eta_seconds,"
         "trials_done,trials_total,trials_stored,mean_success,completed_share,median_completion_time,best_fitness,"
         "trials,trial_duration_simulated_s,key_params,tags,notes\n";
  const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  // a queued one's ETA is the plan's (counting the work ahead) when given
  auto eta = [&](const ExperimentRow& x) -> std::optional<double> {
    if (x.status == Status::kQueued && queued_etas) {
      const auto it = queued_etas->find(x.id);
      return it == queued_etas->end() ? std::nullopt : std::optional<double>(it->second);
    }
    return etaSeconds(x, now);
  };
  for (const ExperimentRow& e : rows) {
    const json j = experimentToJson(e);
    std::string ran;  // seconds it has run: to its end, or to now
    if (const auto start = parseTime(e.started_at))
      ran = csvNumber((e.finished_at.empty() ? now : parseTime(e.finished_at).value_or(now)) - *start);
    // a number field of an object, or an empty cell
    auto number = [](const json& o, const char* key) {
      return o.is_object() && o.contains(key) && o[key].is_number() ? csvNumber(o[key].get<double>()) : std::string();
    };
    const json& k = j["key_params"];
    std::string tagsText;  // tags;separated;so
    for (const std::string& t : e.tags) {
      if (!tagsText.empty()) tagsText += ';';
      tagsText += t;
    }
    out << e.id << ',' << csvText(e.name) << ',' << e.kind << ',' << statusName(e.status) << ',' << e.created_at << ','
        << e.started_at << ',' << e.finished_at << ',' << ran << ',' << number(e.estimate, "wall_seconds") << ','
        << opt(eta(e)) << ',' << e.trials_done << ',' << e.trials_total << ',' << e.stored_trials << ','
        << optStatistic(e.mean_success) << ',' << optStatistic(e.completed_share) << ',' << opt(e.median_completion_time) << ','
        << opt(e.best_fitness) << ',' << csvValue(k.value("trials", json())) << ','
        << number(k, "duration") << ',' << csvText(j["key_params_text"].get<std::string>()) << ','
        << csvText(tagsText) << ',' << csvText(e.notes) << '\n';
  }
}

json resultsToJson(Storage& storage, const ExperimentRow& e, int since) {
  json out = {{"id", e.id}, {"kind", e.kind}, {"status", statusName(e.status)}, {"spec", e.resolved},
              {"provenance", provenanceToJson(e.provenance)}};
  if (e.kind == "evolution") {
    json gens = json::array();
    const std::vector<GenerationRow> rows = storage.generations(e.id);
    std::map<int, json> curves;  // run -> its learning curve
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const GenerationRow& g = rows[i];
      if (const auto& m = g.mean_evaluation)
        curves[g.run].push_back({{"generation", g.generation}, {"trials", m->trials},
                                 {"mean_fitness", m->mean_fitness}, {"mean_success", m->mean_success}});
      if (static_cast<int>(i) <= since) continue;
      json j = generationToJson(g);
      j["index"] = i;
      gens.push_back(std::move(j));
    }
    out["generations"] = std::move(gens);
    json runs = json::array();
    for (const RunRow& r : storage.runs(e.id)) {
      json run = r.outcome;
      run["learning_curve"] = curves.count(r.run) ? curves[r.run] : json::array();
      runs.push_back(std::move(run));
    }
    out["runs"] = runs;
    out["final_controller"] = e.summary.is_object() ? e.summary.value("final_controller", json(nullptr)) : json(nullptr);
    return out;
  }
  json cells = json::array();
  for (const CellRow& c : storage.cells(e.id, since)) {
    const CellStats& s = c.stats;  // (its fields after cell and vars)
    json cell = {{"cell", c.cell}, {"vars", c.vars}};
    cell.update(cellStatsToJson(s));
    cells.push_back(std::move(cell));
  }
  out["cells"] = std::move(cells);
  return out;
}

namespace {
template <class Rows, class Get>
TrialColumns columnsOfRows(const Rows& rows, Get get) {
  TrialColumns c;
  c.success.reserve(rows.size()), c.fitness.reserve(rows.size()), c.completion.reserve(rows.size());
  for (const auto& r : rows) {
    const TrialRow& t = get(r);
    c.success.push_back(t.success);
    c.completion.push_back(t.completion_time);
    c.fitness.push_back(t.fitness);
  }
  return c;
}
}  // namespace

TrialColumns columnsOf(const std::vector<TrialRow>& trials) {
  return columnsOfRows(trials, [](const TrialRow& t) -> const TrialRow& { return t; });
}

TrialColumns columnsOf(const std::vector<const TrialRow*>& trials) {
  return columnsOfRows(trials, [](const TrialRow* t) -> const TrialRow& { return *t; });
}

CellStats statsOf(const std::vector<TrialRow>& trials) {
  const TrialColumns c = columnsOf(trials);
  return cellStats(c.success, c.completion, c.fitness);
}

CellStats statsOf(const std::vector<const TrialRow*>& trials) {
  const TrialColumns c = columnsOf(trials);
  return cellStats(c.success, c.completion, c.fitness);
}

json cellStatsToJson(const CellStats& s) {
  return {{"trials", s.trials},
          {"mean_success", s.mean_success},
          {"std_success", s.std_success},
          {"completed", s.completed},
          {"completion_q1", orNull(s.completion_q1)},
          {"completion_median", orNull(s.completion_median)},
          {"completion_q3", orNull(s.completion_q3)},
          {"mean_fitness", s.mean_fitness}};
}

}  // namespace herdlab::jobs
