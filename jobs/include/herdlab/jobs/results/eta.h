// Times a researcher can plan by: how fast the pool really goes against the estimates
// (its pace), and when a queued experiment will be done, counting the work queued and
// running ahead of it.
//
// An experiment's estimate is the wall time it would take on every worker of the pool on
// a machine as fast as its calibration. The pool's pace is the wall time it takes per
// second of such estimated work, from the experiments running now: the trials each has
// finished since it was last started, at its estimate's seconds per trial, over the wall
// time since. 1 is as calibrated; 1.6 means a machine busy with other work (the
// calibration and the correction learn CPU time; a user waits in wall time).
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "herdlab/jobs/storage/rows.h"

namespace herdlab::jobs {

struct PoolPace {
  std::optional<double> factor;  // wall seconds per estimated second; none without running experiments to tell
  int experiments = 0;           // how many running experiments it is read from
};
// From the running experiments that have run at least kPaceMinSeconds and finished a trial
// since they were last started; `now` in seconds since the epoch.
inline constexpr double kPaceMinSeconds = 5;
PoolPace poolPace(const std::vector<ExperimentRow>& running, double now);

// When each queued experiment will be done, in seconds from now: the pool runs up to
// `max_running` experiments at once, sharing its workers among them, and starts queued
// ones in their order as others end. The work left of each (its trials left at its
// estimate's seconds per trial) is taken at the pool's `pace`. Experiments without an
// estimate are left out (and hold nothing up).
std::map<long, double> queuedEtas(const std::vector<ExperimentRow>& running, const std::vector<ExperimentRow>& queued,
                                  int max_running, double pace);

}  // namespace herdlab::jobs
