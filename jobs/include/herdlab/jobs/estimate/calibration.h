// This machine's calibration (cost_model.h): its trials, how this process measures them
// (HERDLAB_CALIBRATION), and the calibrated model a database keeps per machine and binary.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "herdlab/jobs/estimate/cost_model.h"

namespace herdlab::jobs {

class Storage;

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
//    estimates but not this machine's speed (tests/CMakeLists.txt sets it for every test
//    but the cost model's own).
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

// Who measures a calibration: what a pool is given (PoolOptions::calibrator) and asks when
// its database has none for this machine and binary. Empty: calibrate(), measured once per
// process.
using Calibrator = std::function<Calibration()>;

// The calibrated model for this machine and binary (no correction): from the database, or
// calibrated now and stored (once per process and database; `recalibrate` measures again
// whatever is stored).
CostModel costModelFor(Storage& storage, bool recalibrate = false, const Calibrator& calibrator = {});
// Without a database (e.g. `herdlab run --estimate` before one exists): calibrated once
// per process.
CostModel costModelHere();

}  // namespace herdlab::jobs
