// `herdlab simulate` and `POST /trials`: a few trials of one setup, as JSON.
//
// Request (every field optional):
//   {"controller": "A+P" | [v0..v7] | "v0,...,v7", "shepherds": 3, "active": 5,
//    "passive": 5, "duration": 1500, "seed": 1, "trials": 1, "world": {...},
//    "trajectory": {"every": k}}
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "herdlab/jobs/spec/controllers.h"
#include "herdlab/jobs/spec/problems.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

struct SimulateRequest {
  ControllerRef controller;
  WorldConfig world;
  int shepherds = 3, active = 5, passive = 5;
  double duration_s = 1500.0;
  std::uint64_t seed = 1;
  int trials = 1;
  int trajectory_every = 0;  // frames of trial 0 every k control steps; 0: none
};

// Parses and validates; throws ValidationError listing every problem.
SimulateRequest parseSimulateRequest(const nlohmann::json& request, const ControllerLookup& lookup = {},
                                     int max_trials = 100000);

struct SimulateResult {
  nlohmann::json summary;                // the JSON object printed by `herdlab simulate`
  std::optional<Trajectory> trajectory;  // of trial 0, if asked for
};

// Runs the trials on `threads` threads; trial i has seed trialSeed(seed, 0, i).
SimulateResult simulate(const SimulateRequest& request, int threads);
// The same in two halves, for trials run elsewhere (POST /trials: on the worker pool):
// the setups of the request's trials, and the result of their outcomes (in that order).
std::vector<TrialSetup> trialSetups(const SimulateRequest& request);
SimulateResult summarize(const SimulateRequest& request, std::vector<TrialResult> results);

// A trajectory for replay: {"every", "dt", "radius", "goal", "goal_region_radius",
// "kinds", "frames": [{"t", "poses": [[x, y, heading], ...], "readings": [...]}]}.
nlohmann::json trajectoryToJson(const Trajectory& t, const WorldConfig& world);

}  // namespace herdlab::jobs
