// docs/model.md §4: one trial, from a random initial state to its outcomes.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/metrics.h"
#include "herdlab/simcore/sensors.h"

namespace herdlab {

struct TrialSetup {
  int shepherds = 3;          // m
  int active = 5;             // n_a
  int passive = 5;            // n_p
  double duration_s = 600.0;  // simulated time
  Controller controller{};    // the shepherds' controller
  std::uint64_t seed = 0;     // the trial's own seed (trialSeed(experiment, cell, trial))
  int trajectory_every = 0;   // record a frame every k control steps; 0: none

  // Problems with the setup itself and with it in this world (e.g. too many bodies for
  // the initialisation region). Fields: shepherds, active, passive, duration, controller.
  FieldErrors validate(const WorldConfig& world) const;
};

// One recorded instant of a trial: every body's pose and each shepherd's reading.
struct Frame {
  double t_s = 0;
  std::vector<float> poses;            // x, y, heading for every body, in body order
  std::vector<std::uint8_t> readings;  // I = e + 2 g, per shepherd, as read at t
};

struct Trajectory {
  int every = 0;                  // control steps between frames
  std::vector<BodyKind> kinds;    // body order: shepherds, active, passive
  std::vector<Frame> frames;
};

struct TrialResult {
  std::uint64_t seed = 0;
  TrialMetrics metrics;
  std::optional<Trajectory> trajectory;
  std::string warning;  // non-empty if the simulation broke (then fitness is the worst)
  bool cancelled = false;
};

// Asked once per simulated second; returning true stops the trial early (cancelled).
using StopPredicate = std::function<bool()>;

// Runs one trial. Reads `world` and `setup`, writes nothing else: safe to call from many
// threads at once. Throws std::invalid_argument if setup.validate(world) is not empty,
// std::runtime_error if the bodies could not be placed.
TrialResult runTrial(const WorldConfig& world, const TrialSetup& setup,
                     const StopPredicate& should_stop = {});

// Maximum share of the initialisation region that the bodies' discs may cover; random
// sequential placement jams near 0.55, and gets slow well before.
inline constexpr double kMaxPackingFraction = 0.3;

}  // namespace herdlab
