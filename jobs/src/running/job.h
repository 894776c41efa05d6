// The pool's jobs (private to jobs/src/running): one trial to run (Task), a running
// experiment (Job, with its queue of writes), and what the two kinds of job share. The
// kinds are sweep_job.cpp (cells x trials) and evolution_job.cpp; the scheduler that
// hands their trials to the workers is pool.cpp.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "herdlab/jobs/evolution/evolution.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

// One trial to run.
struct Task {
  int cell = 0;       // sweep kinds: the cell; evolution: the run
  int trial = 0;      // sweep kinds / post-evaluation: the trial; generation: candidate * trials + trial
  bool generation = false;  // an evolution's rating trial (a generation's, the mean's, a re-rating): not stored
  std::uint64_t epoch = 0;  // which generation it belongs to
  TrialSetup setup;
  const WorldConfig* world = nullptr;
};

// A running experiment. Which lock guards what (the order is at the top of Pool):
//  - the pool's mutex_: in_flight, and SweepJob::next_ (next() runs under it);
//  - mutex_, the job's own: everything else the scheduler reads or writes (the batch of
//    finished trials, all of EvolutionJob's state), writes_ and committing_. It is never
//    held across a write to storage or a listener call: those are queued in writes_
//    under it, and run in order by commitQueued() without any lock;
//  - committing_ (under mutex_) marks the one thread that runs the writes; only that
//    thread touches what the writes change (SweepJob::remaining_per_cell_, committed_).
//    A worker that finds another committing leaves its writes to that one and goes on,
//    so a slow commit, a busy database or a slow listener holds up only the thread that
//    commits, never the scheduler nor the other workers.
class Job {
 public:
  Job(Pool& pool, long id, ExperimentSpec spec)
      : pool_(pool), id_(id), spec_(std::move(spec)), total_(spec_.totalTrials()) {}
  virtual ~Job() = default;
  long id() const { return id_; }

  // Loads what was committed. Called once, before the job is scheduled (no lock held,
  // no other thread knows the job yet).
  virtual void load() = 0;
  // The next task, or nullopt if there is none right now (finished, or at a barrier).
  // Under the pool's mutex.
  virtual std::optional<Task> next() = 0;
  // A finished trial (from a worker, without the pool's mutex); commits what is due.
  virtual void trialDone(const Task& task, TrialResult&& result) = 0;
  // Whether every task is done and committed (under the pool's mutex: reads atomics only).
  virtual bool allDone() const = 0;
  // Commits whatever finished (on cancel, failure or shutdown), without the pool's mutex.
  virtual void flush() = 0;

  void fail(const std::string& message) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_.empty()) error_ = message;
    stop_ = true;
  }
  // Stop without an error (shutdown): running trials end, the rest resumes later.
  void requestStop() { stop_ = true; }
  void requestCancel() {
    cancelled_ = true;
    stop_ = true;
  }
  bool stopRequested() const { return stop_.load(); }
  bool cancelled() const { return cancelled_.load(); }
  std::string error() {
    std::lock_guard<std::mutex> lock(mutex_);
    return error_;
  }

  // What its finished trials cost in this process against the calibrated model (sweep
  // kinds; an evolution's stay empty, see CostCorrection), all against one calibration:
  // the newest, should it be replaced meanwhile.
  struct CostSums {
    std::string calibrated_at;  // the calibration's measured_at
    long trials = 0;
    double cpu_seconds = 0, model_seconds = 0;
  };
  void observeCost(const Task& t, double cpu_seconds, const CostModel& model) {
    if (spec_.evolution) return;
    const double predicted = model.trialSeconds(sweepTrialShape(t.setup.shepherds, t.setup.active, t.setup.passive,
                                                                t.setup.duration_s, t.setup.controller, *t.world));
    const std::string& at = model.calibration().measured_at;
    std::lock_guard<std::mutex> lock(mutex_);
    // (ISO 8601 times compare as text) a trial timed against an older calibration than
    // the sums' is left out: a worker may finish it after another began with the new one
    if (at < cost_.calibrated_at) return;
    if (at != cost_.calibrated_at) cost_ = {at};
    ++cost_.trials;
    cost_.cpu_seconds += cpu_seconds;
    cost_.model_seconds += predicted;
  }
  CostSums costSums() {
    std::lock_guard<std::mutex> lock(mutex_);
    return cost_;
  }

  int in_flight = 0;  // guarded by the pool's mutex_
  ExperimentClaim claim;  // held while this pool runs it; set before the job is shared
  // its final status is stored (or held): it no longer counts as running (Pool::stats),
  // though it is in finishing_ until its listeners are told. Guarded by the pool's mutex_.
  bool ended = false;

 protected:
  void progress(long done) {
    Event e;
    e.type = Event::Type::kProgress;
    e.experiment = id_;
    e.status = Status::kRunning;
    e.done = done;
    e.total = total_.load();
    pool_.emit(e);
  }
  void emitEvent(const Event& e) { pool_.emit(e); }
  Storage& storage() { return pool_.storage_; }
  const PoolOptions& options() const { return pool_.options_; }

  // A storage call, tried again while the database is busy (Pool::retryWhileBusy).
  template <typename Fn>
  auto retrying(Fn&& fn) {
    if constexpr (std::is_void_v<std::invoke_result_t<Fn&>>) {
      pool_.retryWhileBusy(fn);
    } else {
      std::optional<std::invoke_result_t<Fn&>> out;
      pool_.retryWhileBusy([&] { out = fn(); });
      return std::move(*out);
    }
  }

  // Under mutex_: a write (and the events that report it) for commitQueued() to run.
  void queueWrite(std::function<void()> write) {
    if (!writes_failed_) writes_.push_back(std::move(write));
  }
  // Without the pool's mutex_ or mutex_: runs the queued writes in the order they were
  // queued, unless another thread is at it (it runs these too, before it stops). If one
  // throws (the database is gone, or busy while the pool shuts down) the later ones are
  // dropped, so that what is stored is always a prefix of what was computed: the next
  // start resumes from there. The scheduler calls flush() only once nothing of the job is
  // in flight, so then nobody else commits and flush() returns with everything written.
  void commitQueued() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (committing_) return;
      committing_ = true;
    }
    for (;;) {
      std::function<void()> write;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (writes_.empty()) {
          committing_ = false;
          return;
        }
        write = std::move(writes_.front());
        writes_.pop_front();
      }
      try {
        write();
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        writes_.clear();
        writes_failed_ = true;
        committing_ = false;
        throw;
      }
    }
  }

  Pool& pool_;
  const long id_;
  ExperimentSpec spec_;  // a sweep's cells only while it runs (SweepJob)
  // the trials it will have run: the spec's, less what runs that CMA-ES stopped early
  // will not run (EvolutionJob::expectedTotal)
  std::atomic<long> total_;
  std::mutex mutex_;
  std::string error_;                         // guarded by mutex_
  std::deque<std::function<void()>> writes_;  // guarded by mutex_
  bool committing_ = false;                   // guarded by mutex_: a thread runs writes_
  bool writes_failed_ = false;                // guarded by mutex_
  CostSums cost_;                             // guarded by mutex_
  std::atomic<bool> stop_{false}, cancelled_{false};
};


// A finished trial as the store keeps it.
TrialRow rowOf(const Task& t, const TrialResult& r);
// A run's post-evaluation of its trials (a cell's statistics: statsOf, results.h).
PostEvaluation postOf(const std::vector<TrialRow>& trials);

// Batches finished trials and commits them (one transaction per batch).
class TrialBatch {
 public:
  void add(TrialRow row) {
    if (rows_.empty()) first_ = std::chrono::steady_clock::now();
    rows_.push_back(std::move(row));
  }
  bool due(const PoolOptions& o) const {
    return !rows_.empty() && (static_cast<int>(rows_.size()) >= o.batch_trials ||
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - first_).count() >= o.batch_seconds);
  }
  bool empty() const { return rows_.empty(); }
  std::vector<TrialRow> take() { return std::exchange(rows_, {}); }

 private:
  std::vector<TrialRow> rows_;
  std::chrono::steady_clock::time_point first_;
};

// The job that runs a spec: an EvolutionJob for an evolution, else a SweepJob.
std::shared_ptr<Job> makeJob(Pool& pool, long id, ExperimentSpec spec);
std::shared_ptr<Job> makeSweepJob(Pool& pool, long id, ExperimentSpec spec);
std::shared_ptr<Job> makeEvolutionJob(Pool& pool, long id, ExperimentSpec spec);
// True once since a job's memory was last freed: Pool::releaseFreedMemory gives it back
// to the system (a large spec's cells are many small allocations, which the allocator
// would otherwise keep). Not done as a job goes: the last reference may go under the
// pool's lock.
bool takeJobFreed();
// The deleter of every job (it marks takeJobFreed()).
void deleteJob(Job* job);

}  // namespace herdlab::jobs
