// What the store keeps, as plain rows: experiments, trials, cells, generations, runs,
// controllers, a whole experiment's archive, and this machine's calibration. No SQL here
// (storage.h reads and writes them), and nothing above the store: spec, estimate,
// evolution, results and running all build on these.
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/provenance.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/simcore/controller.h"

namespace herdlab::jobs {

enum class Status { kQueued, kRunning, kDone, kFailed, kCancelled };
const char* statusName(Status s);
std::optional<Status> statusFromName(const std::string& s);
bool isFinal(Status s);

struct ExperimentRow {
  long id = 0;
  std::string name, kind;
  nlohmann::json spec, resolved, estimate, summary;
  std::string spec_hash;
  Status status = Status::kQueued;
  std::string created_at, started_at, finished_at;  // empty when not yet
  long trials_total = 0, trials_done = 0;
  std::string error;
  // when this process took it up (the latest start or resume), and trials_done then
  std::string resumed_at;
  long resumed_done = 0;
  // what created it (jobs/provenance.h); none for experiments stored before migration 4
  std::optional<Provenance> provenance;
  // how long it has run, over every process that ran it (up to its last commit)
  std::optional<double> wall_seconds;
  // over the trials stored so far (migration 7 keeps the sums; nullopt without any)
  long stored_trials = 0;
  std::optional<double> mean_success, completed_share;
  // the median completion time over the stored trials (never-completed as +infinity;
  // nullopt when it falls among those), computed when the experiment ends: median_current
  // says whether it was computed over the trials stored now
  bool median_current = false;
  std::optional<double> median_completion_time;
  // an evolution's lowest F of any candidate evaluated so far
  std::optional<double> best_fitness;
  // what a researcher wrote on it (PATCH /experiments/{id}; migration 10)
  std::vector<std::string> tags;
  std::string notes;
  // false while `status` (and `error`) is one the database did not take (Storage::holdStatus):
  // the file still says what it said before
  bool status_stored = true;
};

struct TrialRow {
  int cell = 0, trial = 0;
  std::uint64_t seed = 0;
  double success = 0;
  std::optional<double> completion_time;
  double fitness = 0;
  std::string warning;
};

struct CellRow {
  int cell = 0;
  nlohmann::ordered_json vars;
  CellStats stats;
};

// The distribution mean rated on fresh trials (evaluate_every): a learning-curve point.
struct MeanEvaluation {
  int trials = 0;
  double mean_fitness = 0, mean_success = 0;
};

struct GenerationRow {
  int run = 0, generation = 0;
  double best = 0, median = 0, mean = 0, sigma = 0;  // of this generation's ratings
  Controller best_so_far{};
  double best_so_far_fitness = 0;
  std::optional<Controller> mean_values;           // the distribution mean after it (none before schema 6)
  std::optional<MeanEvaluation> mean_evaluation;   // every evaluate_every generations
  nlohmann::json state;  // CMA-ES state
};

struct RunRow {
  int run = 0;
  nlohmann::json outcome;
};

struct ControllerRow {
  std::string name;
  Controller values{};
  std::string source;  // preset | stored | evolved
  std::optional<long> experiment_id;
  std::string description;
  std::string created_at;
};

// A whole finished experiment, as `herdlab import` loads it (jobs/results/archive.h).
struct ExperimentArchive {
  ExperimentRow experiment;  // its id is not kept
  std::vector<TrialRow> trials;
  std::vector<CellRow> cells;
  std::vector<GenerationRow> generations;  // with their states
  std::vector<RunRow> runs;
  std::optional<ControllerRow> controller;  // the evolved controller, if any
};

// This machine's speed relative to the reference, at a few body counts.
struct Calibration {
  std::string machine;      // host name, CPU model and cores
  std::string binary;       // hash of the running executable
  std::string measured_at;  // ISO 8601 UTC
  std::vector<int> bodies;        // the calibration sizes, ascending
  std::vector<double> factors;    // measured CPU time / the reference's, one per size
  double two_worker_efficiency = 0.95;  // trials per second on 2 workers / (2 x on 1)

  nlohmann::json toJson() const;
  static Calibration fromJson(const nlohmann::json& j);  // throws on a malformed one
};

}  // namespace herdlab::jobs
