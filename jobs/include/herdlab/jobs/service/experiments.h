// The rules of a stored experiment's life, one place for the REST routes and the command
// line: cancel, resume and delete, each checked against what is stored and what this
// process's pool runs, and done as one step (a resume and a delete at the same instant:
// one wins, the other is told why not).
#pragma once

#include <mutex>

#include "herdlab/jobs/refusal.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

class Experiments {
 public:
  Experiments(Storage& storage, Pool& pool) : storage_(storage), pool_(pool) {}

  struct Cancelled {
    // true: this pool runs it and stops it (its status becomes cancelled once its workers
    // have stopped); false: nobody ran it, and it is cancelled now
    bool stopping = false;
  };
  // Refused: not found; final already; run by another process on this database.
  Outcome<Cancelled> cancel(long id);

  struct Resumed {
    ExperimentRow before;  // as it was when resumed
    Status status;         // as it is now (queued or running)
  };
  // On from what was committed (failed, cancelled, or left running by a process that
  // died). Refused: not found; done; active on this pool; run by another process.
  Outcome<Resumed> resume(long id);

  // Its rows, trials and results. Refused: not found; not final, or active on this pool.
  Outcome<ExperimentRow> remove(long id);

 private:
  Storage& storage_;
  Pool& pool_;
  std::mutex one_at_a_time_;
};

}  // namespace herdlab::jobs
