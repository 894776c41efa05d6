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
//
// The parts, one file each: reference.h (the shipped table), calibration.h (this
// machine's factors, and who measures them: a Calibrator the pool is given), correction.h
// (from finished experiments), estimate.h (an experiment's wall time). This header is the
// model they make together.
#pragma once

#include <string>
#include <vector>

#include "herdlab/jobs/storage/rows.h"
#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"

namespace herdlab::jobs {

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
  Calibration calibration_;
  CostCorrection correction_;
};


}  // namespace herdlab::jobs
