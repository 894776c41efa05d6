// The evolution study's parameters and results as JSON and CSV (docs/model.md §7 names).
#pragma once

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "herdlab/jobs/evolution/evolution.h"

namespace herdlab::jobs {

// `params` of an evolution spec: scenario (active | passive | combined) or active +
// passive, shepherds, generations, population, sigma0, trials, duration, runs,
// post_evaluations, selection (best-ever | mean | reevaluate), reevaluate_top,
// reevaluate_trials, evaluate_every, evaluate_trials, controller_name. `world` may be null. Throws ValidationError with
// every problem (pointers under /params and /world).
struct EvolutionSpec {
  EvolutionConfig config;
  std::string scenario;         // "active", "passive", "combined", or "" for explicit counts
  std::string controller_name;  // where to save the final controller ("" = generated)
};
EvolutionSpec parseEvolutionParams(const nlohmann::json& params, const nlohmann::json* world, std::uint64_t seed);

nlohmann::json evolutionSetupToJson(const EvolutionSpec& spec);
nlohmann::json runOutcomeToJson(const RunOutcome& r);
nlohmann::json postEvaluationToJson(const PostEvaluation& p);
// The controller a stored run outcome chose (its best, for runs from before selection).
Controller chosenController(const nlohmann::json& run);
// What EvolutionStudy::selectFinal picks the final run by, from stored run outcomes: each
// one's run, fitness seen, post-evaluation trials and mean F, and in `best` its choice.
std::vector<RunOutcome> storedOutcomes(const std::vector<nlohmann::json>& runs);
// A run's best-rated candidates as kept in its CMA-ES state between generations.
nlohmann::json ratedCandidatesToJson(const std::vector<RatedCandidate>& top);
std::vector<RatedCandidate> ratedCandidatesFromJson(const nlohmann::json& j);

}  // namespace herdlab::jobs
