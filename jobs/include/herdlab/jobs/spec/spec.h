// Experiment specs (docs/model.md §7): the JSON a researcher submits, parsed into typed structs
// with every default filled in, validated with every problem at its JSON pointer, and
// expanded into cells x trials.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/spec/evolution_params.h"
#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/problems.h"
#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"

namespace herdlab::jobs {

enum class Kind { kEvolution, kGeneralization, kRatio, kSpeed, kNoise, kEvaluation, kSweep };
const char* kindName(Kind k);
std::optional<Kind> kindFromName(const std::string& name);
const std::vector<std::string>& kindNames();

// One setup of an experiment: trial i of cell c has seed trialSeed(seed, c, i).
struct Cell {
  int index = 0;
  ControllerRef controller;
  std::string scenario;  // "active", "passive", "combined", or "" when counts are given
  int shepherds = 3, active = 5, passive = 5;
  WorldConfig world;
  // The kind's own variables for this cell, in column order (e.g. active_speed; noise
  // goal / element / p; swept parameter paths), as JSON scalars.
  nlohmann::ordered_json vars = nlohmann::ordered_json::object();
};

struct Estimate {
  long trials = 0;
  double simulated_s = 0;
  double wall_s = 0;       // expected on `workers` threads of this machine
  int workers = 0;
  // the cost model's correction from this machine's finished experiments (CostCorrection):
  // the calibrated cost was multiplied by `correction`, the median of `correction_from` of
  // them (0: none yet, 1)
  double correction = 1.0;
  int correction_from = 0;
};

struct ExperimentSpec {
  Kind kind = Kind::kEvaluation;
  std::string name;
  std::uint64_t seed = 1;
  WorldConfig world;            // the spec's world (defaults + overrides)
  int trials = 100;             // per cell (sweep kinds)
  double duration_s = 1500;     // per trial
  std::vector<Cell> cells;      // sweep kinds; empty for evolution
  std::vector<std::string> var_columns;  // the kind's variable columns (after n_p)
  std::optional<EvolutionSpec> evolution;
  nlohmann::json resolved;      // the whole spec with every default filled in

  long totalTrials() const;
  double simulatedSeconds() const;
  double bodySeconds() const;  // simulated seconds times bodies, over every trial
};

// The most one spec may ask for, as an operator sets it (herdlab serve --max-spec-trials,
// --max-spec-body-seconds); 0: no bound. The defaults take about 20 published-size studies.
struct SpecLimits {
  long trials = 10000000;
  double body_seconds = 1e12;
};
// What of `spec` is beyond `limits`, each problem naming its field and the bound (empty:
// within them).
Problems sizeProblems(const ExperimentSpec& spec, const SpecLimits& limits);

// Parses and validates a spec; throws ValidationError listing every problem.
// `lookup` resolves stored controller names (presets are always known).
ExperimentSpec parseSpec(const nlohmann::json& spec, const ControllerLookup& lookup = {});

// The estimate itself: jobs/cost_model.h.
nlohmann::json estimateToJson(const Estimate& e);

// A stable hash of the resolved spec (hex), identifying an experiment for `herdlab run`.
std::string specHash(const nlohmann::json& resolved);


}  // namespace herdlab::jobs
