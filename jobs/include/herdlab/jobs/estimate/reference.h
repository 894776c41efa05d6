// The reference profile, the same on every machine (cost_model.h): the reference table's
// axes and trials, as bench/cost_table measures them into jobs/src/estimate/cost_reference.inc
// (generated: never edited by hand).
#pragma once

#include <vector>

#include "herdlab/jobs/estimate/cost_model.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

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

// The reference machine's CPU seconds of each calibration trial (calibrationPoints()).
const std::vector<double>& calibrationReferenceSeconds();

}  // namespace herdlab::jobs
