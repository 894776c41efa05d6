// The evolution study's results as JSON (docs/model.md §7 names); its parameters are
// spec/evolution_params.h.
#pragma once

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "herdlab/jobs/evolution/evolution.h"

namespace herdlab::jobs {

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
