// Runs independent tasks 0 .. n-1 on a few threads. Results go to slots indexed by the
// task, so the outcome does not depend on the thread count or the order of execution.
#pragma once

#include <functional>

namespace herdlab::jobs {

// Calls fn(i) for every i in [0, n) on `threads` threads (the caller's counts as one).
// The first exception thrown by any task is rethrown after all threads have stopped;
// tasks not yet started are then skipped.
void parallelFor(int n, int threads, const std::function<void(int)>& fn);

}  // namespace herdlab::jobs
