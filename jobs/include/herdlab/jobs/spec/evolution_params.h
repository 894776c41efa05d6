// An evolution spec's parameters (docs/model.md §6, §7): the study's configuration, parsed
// from `params` and validated; the engine that runs it is evolution/.
#pragma once

#include <algorithm>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/simcore/config.h"

namespace herdlab::jobs {

// How a run's final candidate is chosen (docs/model.md §6.4).
enum class Selection {
  kBestEver,    // "best-ever": the highest-rated candidate of the run (the published method)
  kMean,        // "mean": the CMA-ES distribution mean at the end of the run
  kReevaluate,  // "reevaluate": the run's reevaluate_top best-rated candidates, each re-rated
                // on reevaluate_trials fresh trials (the same trials for all), the best kept
};
const char* selectionName(Selection s);
bool selectionFromName(const std::string& name, Selection& out);

struct EvolutionConfig {
  WorldConfig world{};
  int shepherds = 3;             // m
  int active = 5;                // n_a (scenario combined: 5 + 5)
  int passive = 5;               // n_p
  int generations = 500;         // per run
  int population = 20;           // lambda
  double sigma0 = 0.72;          // initial step size (genotype space, z0 = 0)
  int trials = 20;               // trials per candidate evaluation
  double duration_s = 600.0;     // seconds per evaluation trial
  int runs = 30;                 // independent runs
  int post_evaluations = 100;    // fresh trials for each run's choice
  Selection selection = Selection::kBestEver;
  int reevaluate_top = 10;       // selection reevaluate: how many of the best-rated candidates
  int reevaluate_trials = 20;    // ... and on how many fresh trials each is re-rated
  int evaluate_every = 0;        // > 0: every K generations the mean is rated (learning curve)
  int evaluate_trials = 20;      // ... on this many fresh trials
  std::uint64_t seed = 1;

  // Every problem, at "/params/<field>" (and "/world/..." for the world).
  Problems validate() const;
  // Of one run that goes all its generations, and of the whole study.
  long trialsPerRun() const;
  long totalTrials() const;
  double simulatedSeconds() const;
  // Whether the mean is rated after generation g (1-based), and how many of the first g
  // generations had it rated.
  bool evaluatesMeanAfter(int g) const { return evaluate_every > 0 && g % evaluate_every == 0; }
  long meanEvaluationTrials(int g) const {
    return evaluate_every > 0 ? static_cast<long>(g / evaluate_every) * evaluate_trials : 0;
  }
  // the candidates re-rated: reevaluate_top, or all a run rated if it rated fewer
  long reevaluatedCandidates() const {
    return selection == Selection::kReevaluate ? std::min<long>(reevaluate_top, static_cast<long>(generations) * population) : 0;
  }
  long reevaluationTrials() const { return reevaluatedCandidates() * reevaluate_trials; }
};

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

}  // namespace herdlab::jobs
