// What a stored experiment says about one of its trials: its resolved spec read back, and
// a stored trial's own setup (world, controller, bodies, seed) so it can be run again
// exactly (GET /experiments/{id}/replay).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>

#include "herdlab/jobs/refusal.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

// The resolved spec as stored (its own world, whatever today's defaults are); nullopt if it
// no longer resolves (a controller it names is gone).
std::optional<ExperimentSpec> storedSpec(const ExperimentRow& row, const ControllerLookup& lookup);

struct StoredTrial {
  TrialRow stored;              // the committed row
  TrialSetup setup;             // its bodies, duration, controller values and seed
  WorldConfig world;            // its cell's world
  ControllerRef controller;     // the controller by name (an evolution's: "run R best", ...)
  nlohmann::ordered_json vars;  // its cell's variables (an evolution's: run, m, n_a, n_p)
};

// Trial `trial` of cell `cell` of experiment `row` (for an evolution, a post-evaluation
// trial of run `cell`, with the controller that run chose by `selection`). Refused as
// kNotFound for no such trial, cell or finished run, kConflict when the spec no longer
// resolves.
Outcome<StoredTrial> storedTrial(Storage& storage, const ExperimentRow& row, int cell, int trial,
                                 const ControllerLookup& lookup);

}  // namespace herdlab::jobs
