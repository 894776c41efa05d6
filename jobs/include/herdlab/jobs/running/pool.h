// The worker pool: experiments are split into trial tasks that N worker threads
// take in turn from every running experiment (round robin, so a long experiment does not
// starve a short one submitted after it). An evolution runs its generations in order and
// spreads each generation's trials over all workers. Results are committed to Storage in
// batches; an experiment interrupted at any point resumes from what was committed.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "herdlab/jobs/estimate/calibration.h"
#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

// What listeners hear: progress, status changes, new generations.
struct Event {
  enum class Type { kProgress, kStatus, kGeneration } type = Type::kProgress;
  long experiment = 0;
  Status status = Status::kQueued;
  long done = 0, total = 0;
  nlohmann::json data;  // the generation (kGeneration) or the error (kStatus, failed)
};
using Listener = std::function<void(const Event&)>;

struct PoolOptions {
  int workers = 2;
  int max_running = 4;            // experiments running at once; the rest wait, queued
  int batch_trials = 32;          // commit after this many finished trials ...
  double batch_seconds = 0.5;     // ... or this long after the first uncommitted one
  int worker_nice = 0;            // niceness of the worker threads (> 0: other threads, e.g. HTTP, come first)
  // Runs worker `worker`'s trial (0 <= worker < workers). Empty: runTrial in the worker
  // thread. Under MPI some workers stand for other ranks' threads (jobs/running/mpi.h). Whatever
  // runs the trial must return runTrial's metrics, seed and warning exactly.
  std::function<TrialResult(int worker, const WorldConfig&, const TrialSetup&, const StopPredicate&)> run_trial;
  // Measures this machine's calibration when the database has none for it (estimates):
  // empty, calibrate() as HERDLAB_CALIBRATION says (jobs/estimate/calibration.h).
  Calibrator calibrator;
};

class Job;

// The experiment is being run by another process on the same database.
class RunElsewhere : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Pool {
 public:
  Pool(Storage& storage, PoolOptions options = {});
  ~Pool();  // shutdown()
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  // Gives the memory of finished jobs back to the system, if any was freed since the last
  // call (call it without holding anything: it may take a while on a large heap).
  static void releaseFreedMemory();

  // Stored controllers for spec parsing (presets included).
  ControllerLookup controllerLookup();
  // The cost model estimates use: this machine's calibration from the database, measured
  // (about 2 s) and stored on the first call if there is none for this binary (and read
  // again when `herdlab calibrate` has replaced it), with the correction from the
  // experiments finished since on as many workers (read anew at each call). Once there is
  // a calibration (made, or found stored when the pool was made), every sweep experiment
  // this pool finishes adds what its trials cost against it to that correction
  // (Storage::addCostObservation; not with run_trial).
  CostModel costModel();

  // Parses, validates and stores a spec as a queued experiment, and schedules it.
  // Throws ValidationError (and DatabaseBusy). Returns the experiment's id.
  long submit(const nlohmann::json& spec);
  // Schedules an experiment already in storage (queued, failed, cancelled, or unfinished
  // from an earlier process): committed work is kept, the rest is done. Throws
  // RunElsewhere if another process runs it now (see Storage::claim), DatabaseBusy if the
  // database stayed locked.
  void resume(long id);
  // Resumes every experiment storage lists as queued or running, but those another
  // process runs; returns how many.
  int resumeUnfinished();

  // Stops an experiment within a second: running trials stop, nothing more is
  // scheduled, what finished stays stored (a worker commits it and sets the status;
  // wait() sees it). False if it is not running or queued here.
  bool cancel(long id);
  // Blocks until the experiment reaches a final status (done, failed, cancelled) or the
  // pool shuts down; returns its status then.
  Status wait(long id);

  // Trials someone waits for (POST /trials): run on the workers ahead of every
  // experiment's tasks, results in the order of `setups`. Returns nullopt if `abandon`
  // (asked every 100 ms) turned true or the pool shut down first; the trials still running
  // then stop within a simulated second, and it returns once they have. A trial that
  // throws is rethrown once none of them runs any more.
  std::optional<std::vector<TrialResult>> runTrials(const WorldConfig& world, const std::vector<TrialSetup>& setups,
                                                    const std::function<bool()>& abandon = {});

  // Listeners are called from worker threads (and the thread that cancels or resumes),
  // without any of the pool's locks; keep them short and thread-safe. unsubscribe()
  // returns once no call of that listener is running any more (so never from inside it).
  int subscribe(Listener listener);
  void unsubscribe(int token);

  // Stops taking tasks, stops running trials, commits what finished, joins the workers.
  void shutdown();

  struct Stats {
    long queued = 0;           // experiments waiting for a slot
    long running = 0;          // experiments running
    long trials_done = 0;      // trials finished by this pool since it started
    double trials_per_second = 0;  // over the last minute
    int workers = 0;
  };
  Stats stats();
  // The ids of the experiments this pool runs (or is starting, or finishing and not yet
  // ended), and of those waiting for a slot in the order they will start, read at once;
  // and how many run at once.
  struct Order {
    std::vector<long> running, queued;
  };
  Order order();
  int maxRunning() const { return options_.max_running; }
  // Whether this pool runs it or has it queued (or is starting or finishing it). One that
  // is finishing is waited for (up to 2 s) first: its final status is stored before it
  // leaves the pool.
  bool isActive(long id);

 private:
  friend class Job;
  struct TrialRequest;
  struct ListenerSlot;

  void workerLoop(int worker);
  // the worker loop's three steps, under mutex_ (each lets it go while it works): whether
  // it found something to do
  bool startNextLocked(std::unique_lock<std::mutex>& lock);
  bool runRequestedTrialLocked(std::unique_lock<std::mutex>& lock, int worker);
  bool runExperimentTrialLocked(std::unique_lock<std::mutex>& lock, int worker);
  TrialResult runOne(int worker, const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop);
  void emit(const Event& e);
  // Commits what a job finished and records its final status (without mutex_; the job
  // is in finishing_ meanwhile).
  void finishJob(const std::shared_ptr<Job>& job);
  // Calls `write` until the database takes it: while it is busy, waits with a growing
  // pause (at most a second) and tries again; gives up (rethrows) only when the pool
  // shuts down. Nothing is failed for a busy database.
  void retryWhileBusy(const std::function<void()>& write);
  bool activeLocked(long id);  // under mutex_
  // under mutex_: moves a job out of running_ or waiting_ into finishing_
  std::shared_ptr<Job> takeForFinishLocked(const std::shared_ptr<Job>& job);

  Storage& storage_;
  PoolOptions options_;

  // Lock order: mutex_, then a job's Job::mutex_ (the scheduler calls next() and
  // allDone() under both); listeners_mutex_ alone; cost_model_mutex_ alone. No SQLite
  // write and no listener call happens under mutex_ or a Job::mutex_: what is to be
  // written is copied out under the lock, the lock released, then written (one thread at
  // a time per job, in order; see Job in running/job.h). Storage's own locks are taken after
  // these, never before.
  // The calibrated model (no correction), or null until there is one: workers read it for
  // each trial and never make one (a calibration timed beside running trials would be
  // slow). costModel() replaces it when the stored calibration has changed.
  std::shared_ptr<const CostModel> calibratedModel();
  std::mutex cost_model_mutex_;                  // guards calibrated_ (taken under no other lock)
  std::shared_ptr<const CostModel> calibrated_;  // guarded by cost_model_mutex_
  // Stores what a finished job's trials cost here (a sweep kind's, against the calibration).
  void recordCost(Job& job);
  std::mutex mutex_;  // the scheduler's lock: guards every field down to recent_, and Job::in_flight
  std::condition_variable work_cv_;      // a task may be there (workers wait on it)
  std::condition_variable done_cv_;      // an experiment left the pool (wait() waits on it)
  std::condition_variable requests_cv_;  // a synchronous trial finished (runTrials waits on it)
  std::deque<std::shared_ptr<Job>> waiting_;   // queued
  std::vector<std::shared_ptr<Job>> starting_;   // loading, before they run
  std::vector<std::shared_ptr<Job>> running_;
  std::vector<std::shared_ptr<Job>> finishing_;  // committing their last trials and status
  std::deque<std::shared_ptr<TrialRequest>> requests_;  // synchronous trials not all handed out
  std::size_t cursor_ = 0;  // round robin over running_
  bool stopping_ = false;
  std::deque<std::chrono::steady_clock::time_point> recent_;  // finish times (throughput)

  std::vector<std::thread> workers_;  // written by the constructor and shutdown() only
  std::atomic<bool> shutting_down_{false};  // stopping_, readable without mutex_ (running trials ask it)
  std::atomic<long> trials_done_{0};

  std::mutex listeners_mutex_;  // guards listeners_, next_listener_ and each slot's calls
  std::condition_variable listener_idle_;  // a listener call returned
  std::map<int, std::shared_ptr<ListenerSlot>> listeners_;
  int next_listener_ = 1;
};

}  // namespace herdlab::jobs
