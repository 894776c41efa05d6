// What an experiment will cost before it runs: wall time on this machine's workers.
//
// A trial's cost is not proportional to its bodies alone. With free flight (docs/model.md
// §10) a body that is far from every other costs a few additions a step, and one that
// touches another goes through Box2D: a trial is cheap while its elements are spread out
// and several times dearer once they are herded into a clump. So the model has three parts:
//
// - a reference profile, the same on every machine: the CPU cost of a trial after t
//   simulated seconds, for shepherd counts m, element counts n and active shares, with
//   each published controller (A+P, A, P: how much they herd differs by scenario) and
//   with candidates of a first CMA-ES generation (they mostly do not herd), measured on
//   the development machine by bench/cost_table and shipped in
//   jobs/src/estimate/cost_reference.inc;
// - world factors from the same table: how sensor noise (each noise condition and level)
//   and the active elements' speed change a trial's cost, per controller and active
//   share, measured at m = 3, n = 10 (the size of the noise and speed analyses) and
//   applied at any size;
// - a calibration of this machine: one long trial of each of three sizes, timed here (on
//   both cores at once, in two rounds) and divided by the reference's figures for the same
//   trials. It is measured once per machine and binary, stored in the database (table
//   calibrations) and re-measured by `herdlab calibrate` or when either changes;
// - a correction from the experiments this machine finished since that calibration: the
//   CPU time their trials took against what the calibrated model gave for the same trials
//   (table cost_observations), the median of the last few, so that a machine whose speed
//   has moved since its calibration, or that the calibration's seconds caught at a quick
//   moment, is followed by the next estimates.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/storage/rows.h"
#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

struct ExperimentSpec;
struct Estimate;
class Storage;

// The reference profiles: the three published controllers, and candidates of a first
// CMA-ES generation.
enum class CostProfile { kAP = 0, kCandidates = 1, kA = 2, kP = 3 };
constexpr int kCostProfiles = 4;
// A finished controller's profile: A or P when it is one of them, else A+P (an evolved or
// hand-made controller is costed as one that herds).
CostProfile costProfileOf(const Controller& c);

// What the reference profile is looked up by.
struct TrialShape {
  int shepherds = 3, active = 5, passive = 5;
  double duration_s = 600;
  bool evolving = false;  // candidates of an evolution rather than a finished controller
  CostProfile controller = CostProfile::kAP;  // a finished controller's (evolving: ignored)
  WorldConfig world{};  // its sensor noise and element speed are costed (world factors)
};
// A sweep kind's trial (a finished controller), as estimates cost it and the pool
// observes what it took.
TrialShape sweepTrialShape(int shepherds, int active, int passive, double duration_s, const Controller& controller,
                           const WorldConfig& world);

// How this machine's finished experiments ran against the calibrated model: the median,
// over the last kCorrectionExperiments experiments finished here since the calibration on
// as many workers, of each one's trials' CPU time over the calibrated model's figure for
// them, held within [kCorrectionMin, kCorrectionMax]. (The calibration times its trials
// with both cores busy; with one worker the other core idles and trials run differently,
// so one-worker runs correct only one-worker estimates.) Only sweep kinds' trials are
// measured (an evolution's candidates are costed by a learning model whose spread between
// seeds would be mistaken for the machine's), and only experiments whose measured trials
// the model puts at kCorrectionMinSeconds of CPU or more (shorter ones time their start as
// much as their trials).
struct CostCorrection {
  double factor = 1.0;
  int experiments = 0;  // how many it is the median of (0: none, factor 1)
};
constexpr int kCorrectionExperiments = 5;
constexpr double kCorrectionMin = 0.5, kCorrectionMax = 2.0;
constexpr double kCorrectionMinSeconds = 2.0;
// The correction from observed ratios (CPU time / model time, newest first); ratios that
// are not positive and finite are left out.
CostCorrection correctionFrom(const std::vector<double>& ratios);

class CostModel {
 public:
  explicit CostModel(Calibration c, CostCorrection k = {}) : calibration_(std::move(c)), correction_(k) {}
  // CPU seconds one worker of this machine spends on one trial of this shape (the
  // calibrated figure times the correction).
  double trialSeconds(const TrialShape& shape) const;
  // The same on the reference machine (no calibration).
  static double referenceSeconds(const TrialShape& shape);
  // How the shape's world (sensor noise, element speed) scales its default world's cost.
  static double worldFactor(const TrialShape& shape);
  const Calibration& calibration() const { return calibration_; }
  const CostCorrection& correction() const { return correction_; }

 private:
  double factor(int bodies) const;
  // one of the table's profiles, in the default world
  static double profileSeconds(const TrialShape& shape, CostProfile profile);
  Calibration calibration_;
  CostCorrection correction_;
};

// Identifies this machine and this executable (a calibration holds for both); in the
// reference mode (HERDLAB_CALIBRATION, below) the machine's name ends in " (reference)".
std::string machineId();
std::string binaryId();

// The calibration's trials: reference trial 0 of a table point (active share 0.5, A+P)
// up to a checkpoint. bench/cost_table times them for the reference too.
struct CalibrationPoint {
  int shepherds, elements, checkpoint;
};
const std::vector<CalibrationPoint>& calibrationPoints();
// How this process calibrates, from the environment variable HERDLAB_CALIBRATION:
//  - "full" (or unset): calibrate() runs each calibration trial in two rounds, on two
//    threads at once, and keeps the median of the rounds' means (with two rounds, the mean
//    of all four runs);
//  - "quick": one round of trials a fifth as long (each trial's time to a fifth of its
//    checkpoint counts as the whole trial's): for sanitizer and fuzz builds, whose
//    estimates time the instrumentation and whose tests check memory and thread safety
//    (.ci/sanitize.sh sets it); the same code, in a fifth of the time;
//  - "reference": nothing is measured, the machine is taken to be the reference machine
//    (every factor 1), and machineId() ends in " (reference)", so that what it stores is
//    never taken for this machine's by a process that measures: for tests, which need
//    estimates but not this machine's speed (tests/CMakeLists.txt sets it for the server
//    and command-line tests).
// Anything else is refused (std::runtime_error naming the variable).
enum class CalibrationMode { kFull, kQuick, kReference };
CalibrationMode calibrationMode();
int calibrationRounds();      // 2 full, 1 quick
int calibrationShortening();  // 1 full, 5 quick
// CPU seconds here of each calibration trial, measured as calibrate() does;
// bench/cost_table measures the reference this way.
std::vector<double> calibrationSeconds();

// Runs the calibration trials here (about 1 s of CPU, half of it on each of two threads;
// none in the reference mode).
Calibration calibrate();

// The calibrated model for this machine and binary (no correction): from the database, or
// calibrated now and stored (once per process and database; `recalibrate` measures again
// whatever is stored).
CostModel costModelFor(Storage& storage, bool recalibrate = false);
// The correction the database's observations give for this calibration (of its machine and
// binary) on `workers` workers; none if the database cannot be read now.
CostCorrection correctionFor(Storage& storage, const Calibration& calibration, int workers);
// costModelFor's model with that correction: what estimates for `workers` workers use.
CostModel correctedModelFor(Storage& storage, int workers);
// Without a database (e.g. `herdlab run --estimate` before one exists): calibrated once
// per process.
CostModel costModelHere();

// An evolution's candidates herd more as CMA-ES learns, and the learning is counted in
// generations, faster the more trials rate each candidate: with 20 trials per rating the
// candidates cost as much as A+P's trials by generation 17 (a 40-generation run with the
// published settings, docs/reproduction.md); with 3 trials per rating, 24 runs (20 or 40
// generations, λ 10 and 20, three scenarios) cost on average 0.29 of the way from
// first-generation candidates to A+P over their generations 1-20 with both kinds of
// elements, 0.21 with passive ones only and 0.15 with active ones only. So generation g's trials are costed as a share min(1, (g - 1/2) / G)
// of A+P's and the rest as a first generation's, with G = 17 (20 / trials)^0.4
// generations (36 for 3 trials; fitted at 3 and 20 only), times a scenario factor linear
// in the active share: 1.4 with passive elements only, 1 at half, 2 with active ones only.
// Between runs of one spec the share varies a lot (its standard deviation over 20
// generations is about 0.15, so one quick run's time can differ from the estimate by about
// a fifth either way): this is the mean over runs.
double herdingGenerations(int trials_per_rating, double active_share);

// Expected wall time of the experiment on `workers` workers of this machine.
Estimate estimate(const ExperimentSpec& spec, int workers, const CostModel& model);

// CPU seconds this thread has run.
double threadCpuSeconds();

// CPU seconds of this thread at each checkpoint (simulated seconds, ascending) of one
// trial run to the last checkpoint. What the reference table and calibration measure.
std::vector<double> trialCostProfile(const WorldConfig& world, TrialSetup setup, const std::vector<int>& checkpoints_s);

// The reference table's axes (bench/cost_table measures each combination).
struct ReferenceAxes {
  static const std::vector<int>& shepherds();
  static const std::vector<int>& elements();
  static const std::vector<double>& activeShares();
  static const std::vector<int>& checkpoints();
  // trials measured per table point: more where they are cheap (small worlds, which most
  // analyses run and whose trials vary most), at least 2
  static int trialsPerPoint(int shepherds, int elements);
  // The world factors' tables, at m = kWorldShepherds, n = kWorldElements: controllers
  // A+P, A, P; noise levels (each of the 8 noise conditions: goal none/fp/fn x element
  // none/fp/fn but not none/none) and active speeds.
  static constexpr int kWorldShepherds = 3, kWorldElements = 10, kWorldTrialsPerPoint = 5;
  static const std::vector<CostProfile>& worldControllers();
  static const std::vector<double>& noiseLevels();  // ascending, from 0 (no noise)
  static const std::vector<double>& speeds();       // ascending; the default 0.5 among them
  static const std::vector<double>& speedShares();  // active shares > 0
  static constexpr int kNoiseConditions = 8;
  // condition c's sensor noise at level p (goal mode c / 3 + ..., see cost_model.cpp)
  static SensorNoiseConfig noiseCondition(int c, double p);
};
// The setup of reference trial `trial` of a table point: a published controller, or a
// candidate sampled from a first CMA-ES generation (z ~ N(0, 0.72^2), one per trial).
TrialSetup referenceSetup(int shepherds, int elements, double active_share, CostProfile profile, int trial);

}  // namespace herdlab::jobs
