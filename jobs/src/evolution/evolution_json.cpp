#include "herdlab/jobs/evolution/evolution_json.h"

#include <cmath>

#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/scenario.h"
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
    std::string selection;
    if (r.string("selection", selection) && !selectionFromName(selection, c.selection))
      r.problem("/params/selection", "must be \"best-ever\", \"mean\" or \"reevaluate\", got \"" + selection + "\"");
    r.integer("reevaluate_top", c.reevaluate_top, 1, 10000);
    r.integer("reevaluate_trials", c.reevaluate_trials, 1, 100000);
    r.integer("evaluate_every", c.evaluate_every, 0, 100000);
    r.integer("evaluate_trials", c.evaluate_trials, 1, 100000);
    if (r.string("controller_name", spec.controller_name))
      if (const std::string why = controllerNameProblem(spec.controller_name); !why.empty()) r.problem("/params/controller_name", why);
    r.finish();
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
      {"selection", selectionName(c.selection)},
      {"reevaluate_top", c.reevaluate_top},
      {"reevaluate_trials", c.reevaluate_trials},
      {"evaluate_every", c.evaluate_every},
      {"evaluate_trials", c.evaluate_trials},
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
      {"fitness_ci95", {p.fitness_low, p.fitness_high}},
      {"mean_success", s.mean_success},
      {"success_ci95", {p.success_low, p.success_high}},
      {"std_success", s.std_success},
      {"completed", s.completed},
      {"median_completion_time", opt(s.completion_median)},
  };
}

namespace {

json ratedToJson(const RatedCandidate& c) {
  return {{"generation", c.generation}, {"candidate", c.candidate}, {"rating", c.fitness}};
}

json choiceToJson(const RunChoice& c) {
  json j = {{"method", selectionName(c.method)},
            {"values", controllerFromGenotype(c.genotype)},
            {"genotype", c.genotype}};
  j["candidate"] = c.candidate ? ratedToJson(*c.candidate) : json(nullptr);
  if (c.method == Selection::kReevaluate) {
    json re = json::array();
    for (const Reevaluated& r : c.reevaluated) {
      json e = ratedToJson(r.candidate);
      e["mean_fitness"] = r.mean_fitness;
      e["mean_success"] = r.mean_success;
      re.push_back(std::move(e));
    }
    j["reevaluated"] = std::move(re);
  }
  return j;
}

}  // namespace

json runOutcomeToJson(const RunOutcome& r) {
  return {
      {"run", r.run},
      {"generations", r.generations},
      {"stop_reason", stopReasonName(r.stop)},
      {"best", {{"values", r.best}, {"genotype", r.best_genotype}, {"fitness", r.best_fitness}}},
      {"chosen", choiceToJson(r.choice)},
      {"post_evaluation", postEvaluationToJson(r.post)},
  };
}

Controller chosenController(const json& run) {
  // runs stored before selection existed chose their best
  const auto it = run.find("chosen");
  return (it != run.end() ? it->at("values") : run.at("best").at("values")).get<Controller>();
}

std::vector<RunOutcome> storedOutcomes(const std::vector<json>& runs) {
  std::vector<RunOutcome> outcomes;
  for (const json& r : runs) {
    RunOutcome o;
    o.run = r.at("run").get<int>();
    o.best_fitness = r.at("best").at("fitness").get<double>();
    o.post.trials = r.at("post_evaluation").at("trials").get<int>();
    o.post.stats.mean_fitness = r.at("post_evaluation").at("mean_fitness").get<double>();
    o.best = chosenController(r);
    outcomes.push_back(o);
  }
  return outcomes;
}

json ratedCandidatesToJson(const std::vector<RatedCandidate>& top) {
  json out = json::array();
  for (const RatedCandidate& c : top) {
    json e = ratedToJson(c);
    e["genotype"] = c.genotype;
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<RatedCandidate> ratedCandidatesFromJson(const json& j) {
  std::vector<RatedCandidate> out;
  if (!j.is_array()) return out;
  for (const json& e : j)
    out.push_back({e.at("generation").get<int>(), e.at("candidate").get<int>(), e.at("rating").get<double>(),
                   e.at("genotype").get<Genotype>()});
  return out;
}

}  // namespace herdlab::jobs
