#include "herdlab/jobs/results/stored.h"

#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/results/results.h"

namespace herdlab::jobs {

std::optional<ExperimentSpec> storedSpec(const ExperimentRow& row, const ControllerLookup& lookup) {
  try {
    return parseSpec(row.resolved, lookup);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

Outcome<StoredTrial> storedTrial(Storage& storage, const ExperimentRow& row, int cell, int trial,
                                 const ControllerLookup& lookup) {
  const std::string experiment = "experiment " + std::to_string(row.id);
  const bool evolution = row.kind == "evolution";
  std::optional<TrialRow> stored = storage.trial(row.id, cell, trial);
  if (!stored)
    return Refusal{Refusal::Kind::kNotFound, experiment + " has no stored trial " + std::to_string(trial) + " in " +
                                                 (evolution ? "run " : "cell ") + std::to_string(cell), {}};
  const std::optional<ExperimentSpec> spec = storedSpec(row, lookup);
  if (!spec)
    return Refusal{Refusal::Kind::kConflict, experiment + "'s stored spec no longer resolves (a controller it names is gone)", {}};

  StoredTrial out;
  out.stored = *stored;
  if (spec->evolution) {
    // a post-evaluation trial of run `cell`: the controller that run chose for it (its best,
    // the final mean or the best re-rated, by `selection`), in the evolution's scenario
    const EvolutionConfig& cfg = spec->evolution->config;
    bool found = false;
    for (const RunRow& r : storage.runs(row.id))
      if (r.run == cell) {
        out.controller.name = "run " + std::to_string(cell) + " " + selectionName(cfg.selection);
        out.controller.values = chosenController(r.outcome);
        found = true;
      }
    if (!found) return Refusal{Refusal::Kind::kNotFound, experiment + " has no finished run " + std::to_string(cell), {}};
    out.world = cfg.world;
    out.setup.shepherds = cfg.shepherds;
    out.setup.active = cfg.active;
    out.setup.passive = cfg.passive;
    out.setup.duration_s = cfg.duration_s;
    out.vars = {{"run", cell}, {"m", cfg.shepherds}, {"n_a", cfg.active}, {"n_p", cfg.passive}};
  } else {
    if (cell >= static_cast<int>(spec->cells.size()))
      return Refusal{Refusal::Kind::kNotFound, experiment + " has no cell " + std::to_string(cell), {}};
    const Cell& k = spec->cells[static_cast<std::size_t>(cell)];
    out.controller = k.controller;
    out.world = k.world;
    out.setup.shepherds = k.shepherds;
    out.setup.active = k.active;
    out.setup.passive = k.passive;
    out.setup.duration_s = spec->duration_s;
    out.vars = cellVars(k);
  }
  out.setup.controller = out.controller.values;
  out.setup.seed = stored->seed;
  return out;
}

}  // namespace herdlab::jobs
