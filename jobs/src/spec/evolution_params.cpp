#include "herdlab/jobs/spec/evolution_params.h"

#include <cmath>

#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/json_reader.h"
#include "herdlab/jobs/spec/scenario.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using nlohmann::json;

const char* selectionName(Selection s) {
  switch (s) {
    case Selection::kBestEver: return "best-ever";
    case Selection::kMean: return "mean";
    case Selection::kReevaluate: return "reevaluate";
  }
  return "best-ever";
}

bool selectionFromName(const std::string& name, Selection& out) {
  for (Selection s : {Selection::kBestEver, Selection::kMean, Selection::kReevaluate})
    if (name == selectionName(s)) {
      out = s;
      return true;
    }
  return false;
}

Problems EvolutionConfig::validate() const {
  Problems p;
  auto atLeast = [&](const char* field, long v, long lo, long hi) {
    if (v < lo || v > hi)
      p.push_back({std::string("/params/") + field,
                   "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v)});
  };
  atLeast("generations", generations, 1, 100000);
  atLeast("population", population, 2, 10000);
  atLeast("trials", trials, 1, 100000);
  atLeast("runs", runs, 1, 10000);
  atLeast("post_evaluations", post_evaluations, 0, 1000000);
  atLeast("reevaluate_top", reevaluate_top, 1, 10000);
  atLeast("reevaluate_trials", reevaluate_trials, 1, 100000);
  atLeast("evaluate_every", evaluate_every, 0, 100000);
  atLeast("evaluate_trials", evaluate_trials, 1, 100000);
  if (!(sigma0 > 0 && sigma0 <= 100)) p.push_back({"/params/sigma0", "must be a number in (0, 100]"});
  validateWorld(world, "/world", p);
  TrialSetup s{.shepherds = shepherds, .active = active, .passive = passive, .duration_s = duration_s, .controller = Controller{}, .seed = 0};
  for (const FieldError& e : s.validate(world)) p.push_back({"/params/" + e.field, e.problem});
  return p;
}

long EvolutionConfig::trialsPerRun() const {
  return static_cast<long>(generations) * population * trials + meanEvaluationTrials(generations) +
         reevaluationTrials() + post_evaluations;
}

long EvolutionConfig::totalTrials() const { return static_cast<long>(runs) * trialsPerRun(); }

double EvolutionConfig::simulatedSeconds() const { return static_cast<double>(totalTrials()) * duration_s; }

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
  j["scenario"] = orNull(spec.scenario);
  j["controller_name"] = orNull(spec.controller_name);
  return j;
}

}  // namespace herdlab::jobs
