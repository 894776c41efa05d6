// The scheduler: the worker threads, the queue of jobs, and what runs next (fairly, over
// every running experiment); submit, resume, cancel, wait, and the listeners. The jobs
// themselves are job.h, sweep_job.cpp and evolution_job.cpp.
#include "herdlab/jobs/running/pool.h"

#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <set>
#include <type_traits>

#include "herdlab/jobs/estimate/correction.h"
#include "herdlab/jobs/estimate/estimate.h"
#include "herdlab/jobs/estimate/reference.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/simcore/trial.h"
#include "job.h"

namespace herdlab::jobs {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// A synchronous request's trials (runTrials). Guarded by the pool's mutex_ but abandoned.
struct Pool::TrialRequest {
  const WorldConfig* world = nullptr;
  const std::vector<TrialSetup>* setups = nullptr;
  std::vector<TrialResult> results;
  std::size_t next = 0;  // the next trial to hand out
  std::size_t done = 0;  // trials finished
  int in_flight = 0;     // trials running
  std::exception_ptr error;
  std::atomic<bool> abandoned{false};  // nobody waits any more: running trials stop
};

struct Pool::ListenerSlot {
  Listener fn;
  int calls = 0;  // calls running; guarded by listeners_mutex_
};

Pool::Pool(Storage& storage, PoolOptions options) : storage_(storage), options_(options) {
  options_.workers = std::max(1, options_.workers);
  options_.max_running = std::max(1, options_.max_running);
  // a calibration already stored is the model at once (nothing measured), so that what a
  // resumed experiment's trials cost is observed too, not only a submitted one's
  try {
    if (std::optional<Calibration> c = storage_.calibration(machineId(), binaryId()))
      calibrated_ = std::make_shared<const CostModel>(std::move(*c));
  } catch (const std::exception&) {
    // unreadable now: costModel() reads or measures it when first asked
  }
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this, i] { workerLoop(i); });
}

Pool::~Pool() { shutdown(); }

CostModel Pool::costModel() {
  std::shared_ptr<const CostModel> current = calibratedModel();
  // `herdlab calibrate` (another process, say) may have replaced the stored calibration
  std::optional<Calibration> stored;
  if (current) {
    try {
      stored = storage_.calibration(machineId(), binaryId());
    } catch (const std::exception&) {
      // unreadable now: the one this pool has
    }
  }
  if (!current || (stored && stored->measured_at != current->calibration().measured_at)) {
    // the stored one, or measured now and stored (one calibration at a time: costModelFor)
    current = std::make_shared<const CostModel>(costModelFor(storage_, false, options_.calibrator).calibration());
    std::lock_guard<std::mutex> lock(cost_model_mutex_);
    calibrated_ = current;
  }
  return CostModel(current->calibration(), correctionFor(storage_, current->calibration(), options_.workers));
}

std::shared_ptr<const CostModel> Pool::calibratedModel() {
  std::lock_guard<std::mutex> lock(cost_model_mutex_);
  return calibrated_;
}

void Pool::recordCost(Job& job) {
  const Job::CostSums sums = job.costSums();
  if (sums.trials == 0 || sums.model_seconds < kCorrectionMinSeconds) return;
  try {
    retryWhileBusy([&] {
      storage_.addCostObservation({job.id(), machineId(), binaryId(), sums.calibrated_at, options_.workers, sums.trials,
                                   sums.cpu_seconds, sums.model_seconds});
    });
  } catch (const std::exception& e) {
    // shutting down, or the database is gone: the estimates go without this one
    std::cerr << "herdlab: experiment " << job.id() << ": its cost was not stored: " << e.what() << "\n";
  }
}

ControllerLookup Pool::controllerLookup() {
  return [this](const std::string& name) -> std::optional<Controller> {
    if (auto c = storage_.controller(name)) return c->values;
    return std::nullopt;
  };
}

void Pool::releaseFreedMemory() {
  if (!takeJobFreed()) return;
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

long Pool::submit(const json& spec_json) {
  ExperimentSpec spec = parseSpec(spec_json, controllerLookup());
  // resuming parses the resolved spec: it must give the same experiment
  if (parseSpec(spec.resolved, controllerLookup()).resolved != spec.resolved)
    throw std::logic_error("internal error: the resolved spec does not parse back to itself");
  const Estimate est = estimate(spec, options_.workers, costModel());
  const long id = storage_.createExperiment(spec.name, kindName(spec.kind), spec_json, spec.resolved,
                                            specHash(spec.resolved), spec.totalTrials(), estimateToJson(est));
  resume(id);
  return id;
}

void Pool::resume(long id) {
  const std::optional<ExperimentRow> row = storage_.experiment(id);
  if (!row) throw std::invalid_argument("no experiment " + std::to_string(id));
  // the resolved spec carries every value (controllers inline), so it parses the same
  // whatever happened to stored controllers since
  ExperimentSpec spec = parseSpec(row->resolved, controllerLookup());
  std::shared_ptr<Job> job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (activeLocked(id)) return;
    std::optional<ExperimentClaim> claim = storage_.claim(id);
    if (!claim) throw RunElsewhere("experiment " + std::to_string(id) + " is being run by another process on " + storage_.path());
    job = makeJob(*this, id, std::move(spec));
    job->claim = std::move(*claim);
    starting_.push_back(job);  // active (a second resume returns) while its status is written
  }
  auto leave = [&](bool to_waiting) {
    std::lock_guard<std::mutex> lock(mutex_);
    starting_.erase(std::find(starting_.begin(), starting_.end(), job));
    if (to_waiting) waiting_.push_back(job);
    work_cv_.notify_all();  // a worker starts it when there is room
    done_cv_.notify_all();
  };
  try {
    if (row->status != Status::kQueued) storage_.setStatus(id, Status::kQueued);
  } catch (...) {
    leave(false);  // e.g. DatabaseBusy: nothing changed; the claim goes with the job
    throw;
  }
  leave(true);
}

int Pool::resumeUnfinished() {
  int n = 0;
  for (long id : storage_.unfinished()) {
    try {
      resume(id);
      ++n;
    } catch (const RunElsewhere&) {
      // its process goes on with it; it stays out of this pool
    } catch (const ValidationError& e) {
      // stored by an older version that let through what this one refuses (a goal out of
      // Box2D's reach): it fails with the reason, and the pool serves the others
      if (std::optional<ExperimentClaim> claim = storage_.claim(id)) {
        const std::string why = std::string("its stored spec is not valid in this version of herdlab: ") + e.what();
        storage_.setStatus(id, Status::kFailed, why);
        std::cerr << "herdlab: experiment " << id << " failed: " << why << "\n";
      }
    }
  }
  return n;
}

bool Pool::isActive(long id) {
  std::unique_lock<std::mutex> lock(mutex_);
  // One that is finishing has its final status stored first and leaves the pool moments
  // later (once its listeners are told): a caller who saw that status (and resumes or
  // deletes it) waits for it to leave rather than find it still here. Not for long: a
  // database locked by another process can hold a finishing job up.
  const auto finishing = [&] {
    return std::any_of(finishing_.begin(), finishing_.end(), [&](const auto& j) { return j->id() == id; });
  };
  done_cv_.wait_for(lock, std::chrono::seconds(2), [&] { return stopping_ || !finishing(); });
  return activeLocked(id);
}

bool Pool::activeLocked(long id) {
  for (const auto* jobs : {&running_, &starting_, &finishing_})
    for (const auto& j : *jobs)
      if (j->id() == id) return true;
  for (const auto& j : waiting_)
    if (j->id() == id) return true;
  return false;
}

std::shared_ptr<Job> Pool::takeForFinishLocked(const std::shared_ptr<Job>& job) {
  std::shared_ptr<Job> keep = job;  // `job` may be an element of the list it leaves
  if (auto it = std::find(running_.begin(), running_.end(), keep); it != running_.end()) running_.erase(it);
  if (auto it = std::find(waiting_.begin(), waiting_.end(), keep); it != waiting_.end()) waiting_.erase(it);
  finishing_.push_back(keep);
  return keep;
}

namespace {
// What an experiment's error says of an exception: a storage failure is logged here and
// named only generally (its text holds SQL and paths, which the API must not show).
std::string failureMessage(const std::exception& e) {
  if (dynamic_cast<const WriteRefused*>(&e) || dynamic_cast<const DiskFull*>(&e)) {
    std::cerr << "herdlab: storage error: " << e.what() << "\n";
    return std::string("the database did not take a write (") +
           (dynamic_cast<const DiskFull*>(&e) ? "its disk is full" : "it turned read-only, or the disk failed a write") +
           "): the trials committed before are kept; resume the experiment once the database takes writes again";
  }
  if (dynamic_cast<const SqliteError*>(&e)) {
    std::cerr << "herdlab: storage error: " << e.what() << "\n";
    return "the database failed while storing results (the log of the process that ran it has the details)";
  }
  return e.what();
}
}  // namespace

void Pool::finishJob(const std::shared_ptr<Job>& job) {
  std::string error;
  bool stored = true;
  try {
    job->flush();
  } catch (const DatabaseBusy&) {
    stored = false;  // busy while shutting down: the next start resumes from what was committed
  } catch (const std::exception& e) {
    job->fail(failureMessage(e));
  }
  error = job->error();
  Status status = Status::kDone;
  if (!error.empty()) status = Status::kFailed;
  else if (job->cancelled()) status = Status::kCancelled;
  else if (!job->allDone()) {
    status = Status::kFailed;
    error = "internal error: no task left but the experiment is not complete";
  }
  // what its trials cost, before its final status: once that is stored, a caller who sees
  // it may resume or delete it and waits (Pool::isActive) for the job to leave the pool
  if (stored && status == Status::kDone) recordCost(*job);
  if (stored) {
    try {
      retryWhileBusy([&] { storage_.setStatus(job->id(), status, error); });
    } catch (const std::exception& e) {
      if (shutting_down_) {
        // the next start resumes it from what was committed
        std::cerr << "herdlab: experiment " << job->id() << ": its status was not stored: " << e.what() << "\n";
        stored = false;
      } else {
        // the database refuses writes (read-only, a failing or full disk): the status is
        // held, with the claim, shown in place of the stored "running" and stored as soon as
        // the database takes it (herdlab serve tries every 2 s)
        std::cerr << "herdlab: experiment " << job->id() << ": its status (" << statusName(status)
                  << ") was not stored; it is held until the database takes writes again: " << e.what() << "\n";
        storage_.holdStatus(job->id(), status, error, std::move(job->claim));
      }
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job->ended = true;  // what /metrics counts agrees with the status just stored
  }
  if (stored) emit(Event{Event::Type::kStatus, job->id(), status, 0, 0, error.empty() ? json(nullptr) : json(error)});
  // its claim goes before it leaves the pool, not when the last reference to it does (a
  // worker's, a moment later): whoever then resumes it, here or in another process, gets it
  job->claim = ExperimentClaim{};
  std::lock_guard<std::mutex> lock(mutex_);
  finishing_.erase(std::find(finishing_.begin(), finishing_.end(), job));
  done_cv_.notify_all();
  work_cv_.notify_all();  // a slot is free
}

void Pool::retryWhileBusy(const std::function<void()>& write) {
  bool said = false;
  for (std::chrono::milliseconds pause{50};; pause = std::min(pause * 2, std::chrono::milliseconds(1000))) {
    try {
      write();
      if (said) std::cerr << "herdlab: the database takes writes again\n";
      return;
    } catch (const DatabaseBusy& e) {
      if (shutting_down_) throw;
      if (!said) std::cerr << "herdlab: the database is locked by another process; waiting (" << e.what() << ")\n";
      said = true;
    }
    std::this_thread::sleep_for(pause);
  }
}

bool Pool::cancel(long id) {
  std::lock_guard<std::mutex> lock(mutex_);
  // a worker takes it from here (commits, then sets the status): no storage under mutex_
  for (const auto* jobs : {&running_, &starting_, &finishing_})
    for (const auto& j : *jobs)
      if (j->id() == id) {
        j->requestCancel();
        work_cv_.notify_all();
        return true;
      }
  for (const auto& j : waiting_)
    if (j->id() == id) {
      j->requestCancel();
      work_cv_.notify_all();
      return true;
    }
  return false;
}

Status Pool::wait(long id) {
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [&] { return stopping_ || !activeLocked(id); });
  lock.unlock();
  const auto row = storage_.experiment(id);
  return row ? row->status : Status::kFailed;
}

std::optional<std::vector<TrialResult>> Pool::runTrials(const WorldConfig& world, const std::vector<TrialSetup>& setups,
                                                         const std::function<bool()>& abandon) {
  if (setups.empty()) return std::vector<TrialResult>{};
  auto req = std::make_shared<TrialRequest>();
  req->world = &world;
  req->setups = &setups;
  req->results.resize(setups.size());
  std::unique_lock<std::mutex> lock(mutex_);
  if (stopping_) return std::nullopt;
  requests_.push_back(req);
  work_cv_.notify_all();
  bool give_up = false;
  while (req->done < setups.size() && !req->error && !give_up) {
    requests_cv_.wait_for(lock, std::chrono::milliseconds(100));
    if (stopping_) {
      give_up = true;
    } else if (abandon && req->done < setups.size()) {
      lock.unlock();  // it may ask the socket: no system calls under the scheduler's lock
      give_up = abandon();
      lock.lock();
    }
  }
  if (req->done == setups.size() && !req->error) return std::move(req->results);
  // stop what runs, and return only once nothing reads `world` or `setups` any more
  req->abandoned = true;
  if (auto it = std::find(requests_.begin(), requests_.end(), req); it != requests_.end()) requests_.erase(it);
  requests_cv_.wait(lock, [&] { return req->in_flight == 0; });
  if (req->error) std::rethrow_exception(req->error);
  return std::nullopt;
}

int Pool::subscribe(Listener listener) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  listeners_[next_listener_] = std::make_shared<ListenerSlot>(ListenerSlot{std::move(listener), 0});
  return next_listener_++;
}

void Pool::unsubscribe(int token) {
  std::unique_lock<std::mutex> lock(listeners_mutex_);
  auto it = listeners_.find(token);
  if (it == listeners_.end()) return;
  const std::shared_ptr<ListenerSlot> slot = it->second;
  listeners_.erase(it);
  listener_idle_.wait(lock, [&] { return slot->calls == 0; });  // what it captured may go now
}

void Pool::emit(const Event& e) {
  // the listeners are called without listeners_mutex_: a slow one (an event stream whose
  // client reads slowly) holds up only the thread that emits, not every other emitter
  std::vector<std::shared_ptr<ListenerSlot>> slots;
  {
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    for (auto& [token, slot] : listeners_) {
      ++slot->calls;
      slots.push_back(slot);
    }
  }
  for (const auto& slot : slots) {
    try {
      slot->fn(e);
    } catch (const std::exception& ex) {
      std::cerr << "herdlab: an event listener failed: " << ex.what() << "\n";
    }
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    --slot->calls;
    listener_idle_.notify_all();
  }
}

void Pool::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
    shutting_down_ = true;
    for (const auto* jobs : {&running_, &starting_, &finishing_})
      for (const auto& job : *jobs) job->requestStop();
  }
  work_cv_.notify_all();
  done_cv_.notify_all();
  requests_cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
  // commit what finished; the experiments stay 'running' and resume at the next start
  std::vector<std::shared_ptr<Job>> jobs;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs.swap(running_);
    waiting_.clear();
  }
  for (const auto& job : jobs) {
    try {
      job->flush();
    } catch (const std::exception&) {
      // the database is gone or busy: those trials are run again at the next start
    }
  }
}

Pool::Stats Pool::stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  Stats s;
  s.queued = static_cast<long>(waiting_.size());
  s.running = static_cast<long>(running_.size() + starting_.size() +
                                std::count_if(finishing_.begin(), finishing_.end(), [](const auto& j) { return !j->ended; }));
  s.trials_done = trials_done_.load();
  s.workers = options_.workers;
  const auto now = Clock::now();
  while (!recent_.empty() && now - recent_.front() > std::chrono::seconds(60)) recent_.pop_front();
  if (!recent_.empty()) {
    const double span = std::max(1.0, std::chrono::duration<double>(now - recent_.front()).count());
    s.trials_per_second = static_cast<double>(recent_.size()) / span;
  }
  return s;
}

Pool::Order Pool::order() {
  std::lock_guard<std::mutex> lock(mutex_);
  Order o;
  for (const auto* jobs : {&running_, &starting_, &finishing_})
    for (const auto& job : *jobs)
      if (jobs != &finishing_ || !job->ended) o.running.push_back(job->id());
  for (const auto& job : waiting_) o.queued.push_back(job->id());
  return o;
}

TrialResult Pool::runOne(int worker, const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop) {
  return options_.run_trial ? options_.run_trial(worker, world, setup, stop) : runTrial(world, setup, stop);
}

void Pool::workerLoop(int worker) {
  // Linux: niceness is per thread
  if (options_.worker_nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.worker_nice);
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    if (startNextLocked(lock)) continue;                // 1. an experiment to start (or to drop, cancelled while queued)
    if (runRequestedTrialLocked(lock, worker)) continue;  // 2. trials someone waits for, ahead of the experiments'
    if (runExperimentTrialLocked(lock, worker)) continue;  // 3. the next experiment's trial, round robin
    work_cv_.wait(lock);
  }
}

bool Pool::startNextLocked(std::unique_lock<std::mutex>& lock) {
  // storage is read and written without the lock
  auto cancelled = std::find_if(waiting_.begin(), waiting_.end(), [](const auto& j) { return j->cancelled(); });
  if (cancelled != waiting_.end()) {
    const std::shared_ptr<Job> job = takeForFinishLocked(*cancelled);
    lock.unlock();
    finishJob(job);
    lock.lock();
    return true;
  }
  if (waiting_.empty() || static_cast<int>(running_.size() + starting_.size()) >= options_.max_running) return false;
  const std::shared_ptr<Job> job = waiting_.front();
  waiting_.pop_front();
  starting_.push_back(job);
  lock.unlock();
  bool started = true;
  try {
    job->load();
    retryWhileBusy([&] { storage_.setStatus(job->id(), Status::kRunning); });
  } catch (const DatabaseBusy&) {
    started = false;  // shutting down: it stays unfinished and resumes at the next start
  } catch (const std::exception& e) {
    job->fail(failureMessage(e));  // finished (failed) later, like any failed experiment
  }
  if (started) emit(Event{Event::Type::kStatus, job->id(), Status::kRunning, 0, 0, nullptr});
  lock.lock();
  starting_.erase(std::find(starting_.begin(), starting_.end(), job));
  if (started) running_.push_back(job);
  done_cv_.notify_all();
  return true;
}

bool Pool::runRequestedTrialLocked(std::unique_lock<std::mutex>& lock, int worker) {
  if (requests_.empty()) return false;
  const std::shared_ptr<TrialRequest> req = requests_.front();
  const std::size_t i = req->next++;
  if (req->next == req->setups->size()) requests_.pop_front();
  ++req->in_flight;
  lock.unlock();
  TrialResult r;
  std::exception_ptr error;
  try {
    r = runOne(worker, *req->world, (*req->setups)[i], [&] { return req->abandoned.load() || shutting_down_.load(); });
  } catch (...) {
    error = std::current_exception();
  }
  lock.lock();
  if (error) {
    if (!req->error) req->error = error;
  } else if (!r.cancelled) {
    req->results[i] = std::move(r);
    ++req->done;
  }
  --req->in_flight;
  requests_cv_.notify_all();
  return true;
}

bool Pool::runExperimentTrialLocked(std::unique_lock<std::mutex>& lock, int worker) {
  // the next running experiment with a task; one that has ended (nothing in flight) is
  // finished instead
  std::shared_ptr<Job> job, ended;
  std::optional<Task> task;
  for (std::size_t k = 0; k < running_.size(); ++k) {
    const std::size_t at = (cursor_ + k) % running_.size();
    const std::shared_ptr<Job>& candidate = running_[at];
    try {
      task = candidate->next();
    } catch (const std::exception& e) {
      candidate->fail(failureMessage(e));
    }
    if (task) {
      job = candidate;
      cursor_ = (at + 1) % running_.size();
      break;
    }
    if (candidate->in_flight == 0 && (candidate->stopRequested() || candidate->allDone())) {
      ended = takeForFinishLocked(candidate);
      break;
    }
  }
  if (ended) {
    lock.unlock();
    finishJob(ended);
    lock.lock();
    return true;
  }
  if (!task) return false;
  ++job->in_flight;
  lock.unlock();

  // a cancel or shutdown stops it within a simulated second
  try {
    const StopPredicate stop = [&] { return job->stopRequested(); };
    // its CPU time against the calibrated model (runTrial's own, on this thread)
    const std::shared_ptr<const CostModel> calibrated = options_.run_trial ? nullptr : calibratedModel();
    const double cpu0 = calibrated ? threadCpuSeconds() : 0;
    TrialResult r = runOne(worker, *task->world, task->setup, stop);
    if (!r.cancelled) {
      if (calibrated) job->observeCost(*task, threadCpuSeconds() - cpu0, *calibrated);
      trials_done_.fetch_add(1);
      job->trialDone(*task, std::move(r));  // commits what is due, without the lock
    }
  } catch (const std::exception& e) {
    job->fail(failureMessage(e));
  }

  lock.lock();
  recent_.push_back(Clock::now());
  if (recent_.size() > 100000) recent_.pop_front();
  --job->in_flight;
  work_cv_.notify_all();  // a barrier may have opened, or the job has ended
  return true;
}

}  // namespace herdlab::jobs
