// The worker pool (SPEC 9): experiments are split into trial tasks that N worker threads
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

#include "herdlab/jobs/spec.h"
#include "herdlab/jobs/storage.h"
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
  // thread. Under MPI some workers stand for other ranks' threads (jobs/mpi.h). Whatever
  // runs the trial must return runTrial's metrics, seed and warning exactly.
  std::function<TrialResult(int worker, const WorldConfig&, const TrialSetup&, const StopPredicate&)> run_trial;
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

  // Stored controllers for spec parsing (presets included).
  ControllerLookup controllerLookup();

  // Parses, validates and stores a spec as a queued experiment, and schedules it.
  // Throws ValidationError. Returns the experiment's id.
  long submit(const nlohmann::json& spec);
  // Schedules an experiment already in storage (queued, or unfinished from an earlier
  // process): committed work is kept, the rest is done. Throws RunElsewhere if another
  // process runs it now (see Storage::claim).
  void resume(long id);
  // Resumes every experiment storage lists as queued or running, but those another
  // process runs; returns how many.
  int resumeUnfinished();

  // Stops an experiment within a second: running trials stop, nothing more is
  // scheduled, what finished stays stored. False if it is not running or queued here.
  bool cancel(long id);
  // Blocks until the experiment reaches a final status (done, failed, cancelled) or the
  // pool shuts down; returns its status then.
  Status wait(long id);

  // Listeners are called from worker threads; keep them short and thread-safe.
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
  // Whether this pool runs it or has it queued.
  bool isActive(long id);

 private:
  friend class Job;

// The experiment is being run by another process on the same database.
class RunElsewhere : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
  void workerLoop(int worker);
  void emit(const Event& e);
  void startQueued();  // under mutex_
  bool activeLocked(long id);  // under mutex_
  void finished(Job* job);  // under mutex_

  Storage& storage_;
  PoolOptions options_;
  std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  std::deque<std::shared_ptr<Job>> waiting_;  // queued
  std::vector<std::shared_ptr<Job>> running_;
  std::size_t cursor_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
  std::mutex listeners_mutex_;
  std::map<int, Listener> listeners_;
  int next_listener_ = 1;
  std::atomic<long> trials_done_{0};
  std::deque<std::chrono::steady_clock::time_point> recent_;  // finish times (throughput)
};

}  // namespace herdlab::jobs
