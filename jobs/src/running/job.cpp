#include "job.h"

#include "herdlab/jobs/results/results.h"

namespace herdlab::jobs {

TrialRow rowOf(const Task& t, const TrialResult& r) {
  TrialRow row;
  row.cell = t.cell;
  row.trial = t.trial;
  row.seed = r.seed;
  row.success = r.metrics.success;
  row.completion_time = r.metrics.completion_time;
  row.fitness = r.metrics.fitness;
  row.warning = r.warning;
  return row;
}

PostEvaluation postOf(const std::vector<TrialRow>& trials) {
  const TrialColumns c = columnsOf(trials);
  return postEvaluation(c.success, c.completion, c.fitness);
}

namespace {
std::atomic<bool> job_freed{false};
}  // namespace

bool takeJobFreed() { return job_freed.exchange(false); }

void deleteJob(Job* job) {
  delete job;
  job_freed = true;
}

std::shared_ptr<Job> makeJob(Pool& pool, long id, ExperimentSpec spec) {
  if (spec.evolution) return makeEvolutionJob(pool, id, std::move(spec));
  return makeSweepJob(pool, id, std::move(spec));
}

}  // namespace herdlab::jobs
