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
// since they were last started; `now` in seconds since the epoch. The pool's `workers`
// each have a trial under way that the finished count leaves out: half a trial each, on
// average, is counted as done (shared among what runs). Without it an early pace reads
// too slow (two workers and four trials finished: by a quarter). Running experiments that
// have not run long enough are taken to go at the rate of those that have (the pool shares
// its workers alike).
inline constexpr double kPaceMinSeconds = 5;
PoolPace poolPace(const std::vector<ExperimentRow>& running, double now, int workers);

// When each queued experiment will be done, in seconds from now, in two steps, so that one
// more experiment can be played out behind the queue (a dry run: when would it be done if
// submitted now). poolWork: the work left of each (its trials left at its estimate's
// seconds per trial, in wall seconds of the whole pool at the pool's `pace`), what runs
// first, then what waits in the order it starts; experiments without an estimate are left
// out (and hold nothing up). playOut: the pool runs up to `max_running` at once, sharing
// its workers among them, and starts the waiting ones in order as others end; when each
// queued one is done (work that is not a finite, non-negative amount is left out).
struct PoolWork {
  long id = 0;
  double left = 0;
  bool queued = false;
};
std::vector<PoolWork> poolWork(const std::vector<ExperimentRow>& running, const std::vector<ExperimentRow>& queued, double pace);
std::map<long, double> playOut(const std::vector<PoolWork>& order, int max_running);

}  // namespace herdlab::jobs
