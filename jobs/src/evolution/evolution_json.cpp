#include "herdlab/jobs/evolution/evolution_json.h"

#include <cmath>

#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/world_json.h"

namespace herdlab::jobs {

using nlohmann::json;

EvolutionSpec parseEvolutionParams(const json& params, const json* world, std::uint64_t seed) {
  EvolutionSpec spec;
  EvolutionConfig& c = spec.config;
  c.seed = seed;
  Problems problems;
  {
    ObjectReader r(params, "/params", problems);
    const bool has_counts = r.has("active") || r.has("passive");
    if (r.string("scenario", spec.scenario)) {
      if (has_counts)
        r.problem("/params/scenario", "give either scenario or active + passive counts, not both");
      else if (!applyScenario(spec.scenario, 10, c.active, c.passive))
        r.problem("/params/scenario", "must be \"active\", \"passive\" or \"combined\", got \"" + spec.scenario + "\"");
    } else if (has_counts) {
      c.active = c.passive = 0;
      r.integer("active", c.active, 0, 10000);
      r.integer("passive", c.passive, 0, 10000);
    } else {
      spec.scenario = "combined";
    }
    r.integer("shepherds", c.shepherds, 1, 10000);
    r.integer("generations", c.generations, 1, 100000);
    r.integer("population", c.population, 2, 10000);
    r.number("sigma0", c.sigma0);
    r.integer("trials", c.trials, 1, 100000);
    r.number("duration", c.duration_s);
    r.integer("runs", c.runs, 1, 10000);
    r.integer("post_evaluations", c.post_evaluations, 0, 1000000);
    if (r.string("controller_name", spec.controller_name) && spec.controller_name.empty())
      r.problem("/params/controller_name", "must not be empty");
  }
  if (world) applyWorldJson(*world, c.world, "/world", problems);
  if (problems.empty())
    for (Problem& p : c.validate()) problems.push_back(std::move(p));
  if (!problems.empty()) throw ValidationError(std::move(problems));
  return spec;
}

json evolutionSetupToJson(const EvolutionSpec& spec) {
  const EvolutionConfig& c = spec.config;
  json j = {
      {"shepherds", c.shepherds},
      {"active", c.active},
      {"passive", c.passive},
      {"generations", c.generations},
      {"population", c.population},
      {"sigma0", c.sigma0},
      {"trials", c.trials},
      {"duration", c.duration_s},
      {"runs", c.runs},
      {"post_evaluations", c.post_evaluations},
      {"seed", c.seed},
      {"world", worldToJson(c.world)},
  };
  j["scenario"] = spec.scenario.empty() ? json(nullptr) : json(spec.scenario);
  j["controller_name"] = spec.controller_name.empty() ? json(nullptr) : json(spec.controller_name);
  return j;
}

json postEvaluationToJson(const PostEvaluation& p) {
  const CellStats& s = p.stats;
  auto opt = [](const std::optional<double>& x) { return x ? json(*x) : json(nullptr); };
  return {
      {"trials", p.trials},
      {"mean_fitness", s.mean_fitness},
      {"mean_success", s.mean_success},
      {"std_success", s.std_success},
      {"completed", s.completed},
      {"median_completion_time", opt(s.completion_median)},
  };
}

json runOutcomeToJson(const RunOutcome& r) {
  return {
      {"run", r.run},
      {"generations", r.generations},
      {"stop_reason", stopReasonName(r.stop)},
      {"best", {{"values", r.best}, {"genotype", r.best_genotype}, {"fitness", r.best_fitness}}},
      {"post_evaluation", postEvaluationToJson(r.post)},
  };
}

json evolutionResultToJson(const EvolutionSpec& spec, const EvolutionResult& result) {
  json runs = json::array();
  for (const RunOutcome& r : result.runs) runs.push_back(runOutcomeToJson(r));
  json final_controller = {{"values", result.final_controller}, {"run", result.best_run}};
  final_controller["name"] = spec.controller_name.empty() ? json(nullptr) : json(spec.controller_name);
  return {
      {"setup", evolutionSetupToJson(spec)},
      {"runs", std::move(runs)},
      {"best_run", result.best_run},
      {"final_controller", std::move(final_controller)},
  };
}

std::string csvNumber(double x) {
  if (!std::isfinite(x)) return "";
  return json(x).dump();
}

void writeGenerationCsvHeader(std::ostream& out) {
  out << "run,generation,best,median,mean,sigma,v0,v1,v2,v3,v4,v5,v6,v7\n";
}

void writeGenerationCsvRow(std::ostream& out, const GenerationReport& g) {
  out << g.run << ',' << g.generation << ',' << csvNumber(g.best) << ',' << csvNumber(g.median) << ','
      << csvNumber(g.mean) << ',' << csvNumber(g.sigma);
  for (double v : g.best_so_far) out << ',' << csvNumber(v);
  out << '\n';
}

}  // namespace herdlab::jobs
