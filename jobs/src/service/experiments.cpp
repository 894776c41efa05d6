#include "herdlab/jobs/service/experiments.h"

namespace herdlab::jobs {

namespace {
std::string name(long id) { return "experiment " + std::to_string(id); }
Refusal notFound(long id) { return {Refusal::Kind::kNotFound, "no " + name(id), {}}; }
Refusal elsewhere(long id) {
  return {Refusal::Kind::kConflict,
          name(id) + " is being run by another process on this database (a herdlab run, or another herdlab serve)", {}};
}
}  // namespace

Outcome<Experiments::Cancelled> Experiments::cancel(long id) {
  std::lock_guard<std::mutex> lock(one_at_a_time_);
  const auto row = storage_.experiment(id);
  if (!row) return notFound(id);
  if (isFinal(row->status)) return Refusal{Refusal::Kind::kConflict, name(id) + " is " + statusName(row->status) + " already", {}};
  if (pool_.cancel(id)) return Cancelled{true};
  // not this process's: another may run it (herdlab run, MPI rank 0)
  if (!storage_.claim(id)) {
    Refusal r = elsewhere(id);
    r.message += "; stop that process to stop it";
    return r;
  }
  storage_.setStatus(id, Status::kCancelled);  // nobody runs it
  return Cancelled{false};
}

Outcome<Experiments::Resumed> Experiments::resume(long id) {
  std::lock_guard<std::mutex> lock(one_at_a_time_);
  const auto row = storage_.experiment(id);
  if (!row) return notFound(id);
  if (row->status == Status::kDone) return Refusal{Refusal::Kind::kConflict, name(id) + " is done; there is nothing to resume", {}};
  if (pool_.isActive(id))
    return Refusal{Refusal::Kind::kConflict, name(id) + " is " + statusName(row->status) + " in this process already", {}};
  try {
    pool_.resume(id);
  } catch (const RunElsewhere&) {
    return elsewhere(id);
  }
  const auto now = storage_.experiment(id);
  return Resumed{*row, now ? now->status : Status::kQueued};
}

Outcome<ExperimentRow> Experiments::remove(long id) {
  std::lock_guard<std::mutex> lock(one_at_a_time_);
  const auto row = storage_.experiment(id);
  if (!row) return notFound(id);
  if (!isFinal(row->status) || pool_.isActive(id))
    return Refusal{Refusal::Kind::kConflict, name(id) + " is " + statusName(row->status) + "; cancel it first", {}};
  storage_.deleteExperiment(id);
  return *row;
}

}  // namespace herdlab::jobs
