#include "herdlab/jobs/results/eta.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "herdlab/jobs/results/results.h"

namespace herdlab::jobs {

namespace {
// The estimate's wall seconds per trial on the whole pool; none without an estimate.
std::optional<double> estimatedPerTrial(const ExperimentRow& e) {
  if (!e.estimate.is_object() || !e.estimate.contains("wall_seconds") || !e.estimate["wall_seconds"].is_number() ||
      e.trials_total <= 0)
    return std::nullopt;
  return e.estimate["wall_seconds"].get<double>() / static_cast<double>(e.trials_total);
}
}  // namespace

PoolPace poolPace(const std::vector<ExperimentRow>& running, double now, int workers) {
  // estimated seconds of work the pool does per wall second, summed over what runs
  double rate = 0;
  PoolPace pace;
  const long sharing = std::count_if(running.begin(), running.end(), [](const ExperimentRow& e) { return e.status == Status::kRunning; });
  // each running one's workers (the pool shares them), each half way through a trial
  const double under_way = sharing > 0 ? 0.5 * std::max(0, workers) / static_cast<double>(sharing) : 0;
  for (const ExperimentRow& e : running) {
    const bool resumed = !e.resumed_at.empty();
    const auto since = parseTime(resumed ? e.resumed_at : e.started_at);
    const long done = e.trials_done - (resumed ? e.resumed_done : 0);
    const auto per_trial = estimatedPerTrial(e);
    if (e.status != Status::kRunning || !since || done <= 0 || !per_trial || now - *since < kPaceMinSeconds) continue;
    rate += (static_cast<double>(done) + under_way) * *per_trial / (now - *since);
    ++pace.experiments;
  }
  // the ones that have not run long enough to tell share the workers too, each (the pool
  // shares them alike) at the rate of those that have: without them, experiments started
  // together read as if the first few had the pool to themselves
  if (pace.experiments > 0) rate *= static_cast<double>(sharing) / pace.experiments;
  if (pace.experiments > 0 && rate > 0) pace.factor = 1 / rate;
  return pace;
}

std::vector<PoolWork> poolWork(const std::vector<ExperimentRow>& running, const std::vector<ExperimentRow>& queued, double pace) {
  std::vector<PoolWork> order;  // what runs, then what waits, in the order it starts
  for (const auto* list : {&running, &queued})
    for (const ExperimentRow& e : *list)
      if (const auto per_trial = estimatedPerTrial(e))
        order.push_back({e.id, std::max(0.0, static_cast<double>(e.trials_total - e.trials_done) * *per_trial * pace),
                         list == &queued});
  return order;
}

std::map<long, double> playOut(const std::vector<PoolWork>& all, int max_running) {
  // work that is not a finite amount is left out (it would never end)
  std::vector<PoolWork> order;
  std::copy_if(all.begin(), all.end(), std::back_inserter(order), [](const PoolWork& w) { return std::isfinite(w.left) && w.left >= 0; });
  std::map<long, double> done_at;
  // processor sharing among the first max_running: the one with least left ends first
  const std::size_t slots = static_cast<std::size_t>(std::max(1, max_running));
  std::vector<PoolWork> active;
  std::size_t next = 0;
  double t = 0;
  while (next < order.size() || !active.empty()) {
    while (active.size() < slots && next < order.size()) active.push_back(order[next++]);
    const auto first = std::min_element(active.begin(), active.end(), [](const PoolWork& a, const PoolWork& b) { return a.left < b.left; });
    const double share = static_cast<double>(active.size());
    const double step = first->left * share;  // until it ends, each gets 1/share of the pool
    const double spent = first->left;
    t += step;
    for (PoolWork& w : active) w.left -= spent;
    std::vector<PoolWork> still;
    for (const PoolWork& w : active) {
      if (w.left <= 1e-12) {
        if (w.queued) done_at[w.id] = t;
      } else {
        still.push_back(w);
      }
    }
    active = std::move(still);
  }
  return done_at;
}

}  // namespace herdlab::jobs
