// An experiment's results as tidy CSV and JSON, read from storage.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>

#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

// A cell's variables in column order: controller, scenario, m, n_a, n_p, then the kind's.
nlohmann::ordered_json cellVars(const Cell& cell);
// "A+P", or the 8 values joined by ';' for an inline controller.
std::string controllerLabel(const ControllerRef& c);

// trials.csv: experiment_id, kind, cell, controller, scenario, m, n_a, n_p, <kind vars>,
// trial, seed, success, completion_time, fitness. For an evolution: the post-evaluation
// trials, with `run` for the cell and the run's best controller.
void writeTrialsCsv(Storage& storage, const ExperimentRow& e, const ExperimentSpec& spec, std::ostream& out);
// cells.csv: the same cell columns, then trials, mean_success, std_success, completed,
// completion_q1, completion_median, completion_q3, mean_fitness.
void writeCellsCsv(Storage& storage, const ExperimentRow& e, const ExperimentSpec& spec, std::ostream& out);
// generations.csv: experiment_id, run, generation, then of that generation's ratings
// generation_best, generation_median, generation_mean, then sigma after it,
// best_so_far_fitness and best_so_far_v0 .. v7 (the best-rated candidate of the run so
// far), mean_v0 .. v7 (the distribution mean after it), and mean_eval_trials,
// mean_eval_fitness, mean_eval_success (the mean rated on fresh trials, every
// evaluate_every generations; empty otherwise, and empty for generations stored before).
void writeGenerationsCsv(Storage& storage, const ExperimentRow& e, std::ostream& out);
// A generation row as JSON (GET /results, the archive with its "state", pool events),
// and back (the archive).
nlohmann::json generationToJson(const GenerationRow& g);
GenerationRow generationFromJson(const nlohmann::json& j);

// Seconds left: from the throughput since the experiment was last started or resumed,
// or the estimate before a trial finished since; 0 when done, none when failed or
// cancelled. `now`: seconds since the epoch (default: the clock).
// Seconds since the epoch of an ISO 8601 UTC time as Storage::now() writes it; nullopt if
// it is not one.
std::optional<double> parseTime(const std::string& iso);

std::optional<double> etaSeconds(const ExperimentRow& e, std::optional<double> now = std::nullopt);
// The experiment as JSON: id, name, kind, status, progress, timestamps, error, estimate,
// the list's aggregates (trials_stored, mean_success, completed_share,
// median_completion_time, best_fitness) and its key parameters.
nlohmann::json experimentToJson(const ExperimentRow& e);
// The parameters that tell experiments of a kind apart, from its resolved spec: trials,
// duration, controllers, scenario(s), m, n (or n_a, n_p), and the kind's own (n_a of a
// ratio, active_speed, the noise conditions and levels p, a sweep's parameters, an
// evolution's generations, population and runs).
nlohmann::ordered_json keyParams(const std::string& kind, const nlohmann::json& resolved);
// Those in one line: "100 × 1500 s · A, P, A+P · m 3 · n 10 · n_a 0–10 (11 values)".
std::string keyParamsText(const nlohmann::ordered_json& key_params);
// Of a finished experiment: estimated wall time / actual - 1 (+0.1: estimated 10 % long).
std::optional<double> estimateError(const ExperimentRow& e);
// The experiment list as CSV (GET /experiments.csv), one row per experiment:
// id, name, kind, status, created_at, started_at, finished_at, wall_seconds (up to now
// while it runs), wall_estimate_seconds, wall_eta_seconds, trials_done, trials_total,
// trials_stored, mean_success, completed_share, median_completion_time, best_fitness,
// trials, trial_duration_simulated_s, key_params (keyParamsText), tags (joined by ';'),
// notes. A queued experiment's ETA is `queued_etas`' (eta.h) when given.
void writeExperimentsCsv(const std::vector<ExperimentRow>& rows, std::ostream& out,
                         const std::map<long, double>* queued_etas = nullptr);
// Its results: the resolved spec, cells (only those with index > since_cell), and for an
// evolution generations (after since_generation rows), runs and the final controller.
// Trials' outcomes as the statistics take them, in the order given.
struct TrialColumns {
  std::vector<double> success, fitness;
  std::vector<std::optional<double>> completion;
};
TrialColumns columnsOf(const std::vector<TrialRow>& trials);
TrialColumns columnsOf(const std::vector<const TrialRow*>& trials);
// A cell's statistics of its trials, in the order given (the order a run computes them in
// gives them bit for bit).
CellStats statsOf(const std::vector<TrialRow>& trials);
CellStats statsOf(const std::vector<const TrialRow*>& trials);
// Its fields as GET /experiments/{id}/results gives them (trials, mean_success,
// std_success, completed, completion_q1, completion_median, completion_q3, mean_fitness).
nlohmann::json cellStatsToJson(const CellStats& s);

nlohmann::json resultsToJson(Storage& storage, const ExperimentRow& e, int since = -1);

}  // namespace herdlab::jobs
