#include "herdlab/jobs/pool.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <set>

#include "herdlab/jobs/cmaes_json.h"
#include "herdlab/jobs/evolution.h"
#include "herdlab/jobs/results.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// One trial to run.
struct Task {
  int cell = 0;       // sweep kinds: the cell; evolution: the run
  int trial = 0;      // sweep kinds / post-evaluation: the trial; generation: candidate * trials + trial
  bool generation = false;  // an evaluation trial of the current generation (not stored)
  std::uint64_t epoch = 0;  // which generation it belongs to
  TrialSetup setup;
  const WorldConfig* world = nullptr;
};

// A running experiment. The pool's mutex guards scheduling (next(), in_flight_); the
// job's own mutex guards its results.
class Job {
 public:
  Job(Pool& pool, long id, ExperimentSpec spec) : pool_(pool), id_(id), spec_(std::move(spec)) {}
  virtual ~Job() = default;
  long id() const { return id_; }

  // Loads what was committed. Called once, before the first next().
  virtual void load() = 0;
  // The next task, or nullopt if there is none right now (finished, or at a barrier).
  virtual std::optional<Task> next() = 0;
  // A finished trial (from a worker, without the pool's mutex).
  virtual void complete(const Task& task, TrialResult&& result) = 0;
  // Whether every task is done and committed.
  virtual bool complete() const = 0;
  // Commits whatever finished (on cancel, failure or shutdown).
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

  int in_flight = 0;  // guarded by the pool's mutex
  ExperimentClaim claim;  // held while this pool runs it

 protected:
  void progress(long done) {
    Event e;
    e.type = Event::Type::kProgress;
    e.experiment = id_;
    e.status = Status::kRunning;
    e.done = done;
    e.total = spec_.totalTrials();
    pool_.emit(e);
  }
  void emitEvent(const Event& e) { pool_.emit(e); }
  Storage& storage() { return pool_.storage_; }
  const PoolOptions& options() const { return pool_.options_; }

  Pool& pool_;
  const long id_;
  const ExperimentSpec spec_;
  std::mutex mutex_;
  std::string error_;
  std::atomic<bool> stop_{false}, cancelled_{false};
};

namespace {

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

CellStats statsOf(const std::vector<TrialRow>& trials) {
  std::vector<double> success, fitness;
  std::vector<std::optional<double>> completion;
  for (const TrialRow& t : trials) {
    success.push_back(t.success);
    fitness.push_back(t.fitness);
    completion.push_back(t.completion_time);
  }
  return cellStats(success, completion, fitness);
}

// Batches finished trials and commits them (one transaction per batch).
class TrialBatch {
 public:
  void add(TrialRow row) {
    if (rows_.empty()) first_ = Clock::now();
    rows_.push_back(std::move(row));
  }
  bool due(const PoolOptions& o) const {
    return !rows_.empty() && (static_cast<int>(rows_.size()) >= o.batch_trials ||
                              std::chrono::duration<double>(Clock::now() - first_).count() >= o.batch_seconds);
  }
  bool empty() const { return rows_.empty(); }
  std::vector<TrialRow> take() { return std::exchange(rows_, {}); }

 private:
  std::vector<TrialRow> rows_;
  Clock::time_point first_;
};

// ratio, speed, noise, generalization, evaluation, sweep: cells x trials.
class SweepJob : public Job {
 public:
  using Job::Job;

  void load() override {
    const auto committed = storage().committedTrials(id_);
    committed_ = static_cast<long>(committed.size());
    remaining_per_cell_.assign(spec_.cells.size(), spec_.trials);
    for (const auto& [cell, trial] : committed)
      if (cell >= 0 && cell < static_cast<int>(spec_.cells.size())) --remaining_per_cell_[cell];
    for (const Cell& c : spec_.cells)
      for (int t = 0; t < spec_.trials; ++t)
        if (!committed.count({c.index, t})) pending_.push_back({c.index, t});
    // cells complete before this process (e.g. killed before their aggregates)
    const auto stored = storage().cells(id_);
    std::set<int> have;
    for (const CellRow& c : stored) have.insert(c.cell);
    for (const Cell& c : spec_.cells)
      if (remaining_per_cell_[c.index] == 0 && !have.count(c.index)) writeCell(c.index);
  }

  std::optional<Task> next() override {
    if (stopRequested() || next_ >= pending_.size()) return std::nullopt;
    const auto [cell, trial] = pending_[next_++];
    const Cell& c = spec_.cells[cell];
    Task t;
    t.cell = cell;
    t.trial = trial;
    t.world = &c.world;
    t.setup = {.shepherds = c.shepherds, .active = c.active, .passive = c.passive, .duration_s = spec_.duration_s,
               .controller = c.controller.values,
               .seed = trialSeed(spec_.seed, static_cast<std::uint64_t>(cell), static_cast<std::uint64_t>(trial))};
    return t;
  }

  void complete(const Task& task, TrialResult&& r) override {
    std::lock_guard<std::mutex> lock(mutex_);
    batch_.add(rowOf(task, r));
    ++finished_;
    if (batch_.due(options()) || finished_ == static_cast<long>(pending_.size())) flushLocked();
  }

  bool complete() const override { return committed_ == spec_.totalTrials(); }

  void flush() override {
    std::lock_guard<std::mutex> lock(mutex_);
    flushLocked();
  }

 private:
  void flushLocked() {
    if (batch_.empty()) return;
    std::vector<TrialRow> rows = batch_.take();
    storage().commitTrials(id_, rows, committed_ + static_cast<long>(rows.size()));
    committed_ += static_cast<long>(rows.size());
    // aggregates of the cells this batch completed
    for (const TrialRow& row : rows)
      if (--remaining_per_cell_[row.cell] == 0) writeCell(row.cell);
    progress(committed_);
  }

  void writeCell(int cell) {
    CellRow c;
    c.cell = cell;
    c.vars = cellVars(spec_.cells[cell]);
    c.stats = statsOf(storage().trials(id_, cell));
    storage().putCell(id_, c);
  }

  std::vector<std::pair<int, int>> pending_;  // (cell, trial) not committed when loaded
  std::size_t next_ = 0;                      // guarded by the pool's mutex
  std::vector<int> remaining_per_cell_;
  long committed_ = 0, finished_ = 0;
  TrialBatch batch_;
};

// evolution: runs in order; each run's generations in order, each generation's
// lambda x trials trials over all workers; then the run's post-evaluation.
class EvolutionJob : public Job {
 public:
  EvolutionJob(Pool& pool, long id, ExperimentSpec spec)
      : Job(pool, id, std::move(spec)), study_(spec_.evolution->config), cfg_(study_.config()) {}

  void load() override {
    for (const RunRow& r : storage().runs(id_)) {
      runs_done_.push_back(r.outcome);
      run_ = std::max(run_, r.run + 1);
    }
    if (run_ < cfg_.runs) startRun();
    else writeFinal();  // killed after the last run, before the final controller
  }

  std::optional<Task> next() override {
    if (stopRequested() || run_ >= cfg_.runs) return std::nullopt;
    std::lock_guard<std::mutex> lock(mutex_);
    if (phase_ == Phase::kGeneration) {
      if (handed_ == 0 && !asked_) ask();
      if (handed_ >= total_in_generation()) return std::nullopt;  // barrier: wait for tell()
      const int task = handed_++;
      const int c = task / cfg_.trials, t = task % cfg_.trials;
      Task out;
      out.cell = run_;
      out.trial = task;
      out.generation = true;
      out.epoch = epoch_;
      out.world = &cfg_.world;
      out.setup = study_.evaluationTrial(run_, es_->state().generation, c, t, controllers_[c]);
      return out;
    }
    if (post_next_ >= post_pending_.size()) return std::nullopt;
    const int t = post_pending_[post_next_++];
    Task out;
    out.cell = run_;
    out.trial = t;
    out.epoch = epoch_;
    out.world = &cfg_.world;
    out.setup = study_.postTrial(run_, t, best_controller_);
    return out;
  }

  void complete(const Task& task, TrialResult&& r) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (task.epoch != epoch_) return;  // stale (cannot happen: barriers)
    if (task.generation) {
      trial_f_[task.trial] = r.metrics.fitness;
      if (++finished_in_generation_ == total_in_generation()) tell();
      return;
    }
    batch_.add(rowOf(task, r));
    ++post_finished_;
    if (batch_.due(options()) || post_finished_ == static_cast<long>(post_pending_.size())) flushLocked();
    if (post_committed_ == cfg_.post_evaluations) finishRun();
  }

  bool complete() const override { return run_ >= cfg_.runs && final_written_; }

  void flush() override {
    std::lock_guard<std::mutex> lock(mutex_);
    flushLocked();
  }

 private:
  enum class Phase { kGeneration, kPost };
  int total_in_generation() const { return cfg_.population * cfg_.trials; }

  long trialsDone() const {
    long done = 0;
    for (const json& r : runs_done_)
      done += r["generations"].get<long>() * total_in_generation() + r["post_evaluation"]["trials"].get<long>();
    if (run_ < cfg_.runs && es_) done += static_cast<long>(es_->state().generation) * total_in_generation() + post_committed_;
    return done;
  }

  // a run from scratch or from its last committed generation
  void startRun() {
    std::optional<CmaesState> resume;
    if (auto g = storage().lastGeneration(id_, run_)) resume = cmaesStateFromJson(g->state);
    es_.emplace(study_.startRun(run_, resume));
    ++epoch_;
    handed_ = finished_in_generation_ = 0;
    asked_ = false;
    if (es_->stopped()) startPost();
    else phase_ = Phase::kGeneration;
  }

  void ask() {
    const std::vector<Eigen::VectorXd>& x = es_->ask();
    controllers_.resize(x.size());
    for (std::size_t c = 0; c < x.size(); ++c) controllers_[c] = controllerFromGenotype(genotypeOf(x[c]));
    trial_f_.assign(static_cast<std::size_t>(total_in_generation()), 0.0);
    asked_ = true;
  }

  void tell() {
    const std::vector<double> f = study_.candidateFitness(trial_f_);
    es_->tell(f);
    const GenerationReport rep = EvolutionStudy::report(run_, *es_, f);
    GenerationRow row;
    row.run = rep.run;
    row.generation = rep.generation;
    row.best = rep.best;
    row.median = rep.median;
    row.mean = rep.mean;
    row.sigma = rep.sigma;
    row.best_so_far = rep.best_so_far;
    row.best_so_far_fitness = rep.best_so_far_fitness;
    row.state = cmaesStateToJson(*rep.state);
    storage().commitGeneration(id_, row, trialsDone());
    Event e;
    e.type = Event::Type::kGeneration;
    e.experiment = id_;
    e.status = Status::kRunning;
    e.done = trialsDone();
    e.total = spec_.totalTrials();
    e.data = {{"run", row.run}, {"generation", row.generation}, {"best", row.best}, {"median", row.median},
              {"mean", row.mean}, {"sigma", row.sigma}, {"best_so_far", row.best_so_far}};
    emitEvent(e);
    progress(trialsDone());
    ++epoch_;
    handed_ = finished_in_generation_ = 0;
    asked_ = false;
    if (es_->stopped()) startPost();
  }

  void startPost() {
    phase_ = Phase::kPost;
    best_controller_ = controllerFromGenotype(genotypeOf(es_->state().best_x));
    std::set<int> have;
    for (const TrialRow& t : storage().trials(id_, run_)) have.insert(t.trial);
    post_pending_.clear();
    for (int t = 0; t < cfg_.post_evaluations; ++t)
      if (!have.count(t)) post_pending_.push_back(t);
    post_committed_ = static_cast<long>(have.size());
    post_next_ = 0;
    post_finished_ = 0;
    if (post_committed_ == cfg_.post_evaluations) finishRun();
  }

  void flushLocked() {
    if (batch_.empty()) return;
    std::vector<TrialRow> rows = batch_.take();
    post_committed_ += static_cast<long>(rows.size());
    storage().commitTrials(id_, rows, trialsDone());
    progress(trialsDone());
  }

  void finishRun() {
    const std::vector<TrialRow> post = storage().trials(id_, run_);
    const RunOutcome out = EvolutionStudy::outcome(run_, *es_, PostEvaluation{static_cast<int>(post.size()), statsOf(post)});
    const json j = runOutcomeToJson(out);
    storage().commitRun(id_, RunRow{run_, j});
    runs_done_.push_back(j);
    ++run_;
    post_committed_ = 0;
    if (run_ < cfg_.runs) startRun();
    else writeFinal();
  }

  void writeFinal() {
    // the run whose best has the lowest post-evaluated mean F (EvolutionStudy::selectFinal)
    std::vector<RunOutcome> outcomes;
    for (const json& r : runs_done_) {
      RunOutcome o;
      o.run = r["run"].get<int>();
      o.best_fitness = r["best"]["fitness"].get<double>();
      o.post.trials = r["post_evaluation"]["trials"].get<int>();
      o.post.stats.mean_fitness = r["post_evaluation"]["mean_fitness"].get<double>();
      o.best = r["best"]["values"].get<Controller>();
      outcomes.push_back(o);
    }
    const int best = EvolutionStudy::selectFinal(outcomes);
    std::string name = spec_.evolution->controller_name;
    if (name.empty()) name = "evolved-" + std::to_string(id_);
    ControllerRow c{name, outcomes[best].best, "evolved", id_,
                    "evolved by experiment " + std::to_string(id_) + " (" + spec_.name + "), run " +
                        std::to_string(outcomes[best].run),
                    ""};
    if (!storage().addController(c)) {
      // the name is taken (e.g. a rerun): keep the first, save this one under its id
      if (auto existing = storage().controller(name); !existing || existing->experiment_id != id_) {
        c.name = name + "-" + std::to_string(id_);
        storage().addController(c);
      }
    }
    storage().setSummary(id_, {{"final_controller", {{"name", c.name}, {"values", c.values}, {"run", outcomes[best].run}}}});
    final_written_ = true;
  }

  const EvolutionStudy study_;
  const EvolutionConfig& cfg_;
  std::vector<json> runs_done_;
  int run_ = 0;
  Phase phase_ = Phase::kGeneration;
  std::optional<Cmaes> es_;
  std::uint64_t epoch_ = 0;
  bool asked_ = false;
  int handed_ = 0, finished_in_generation_ = 0;
  std::vector<Controller> controllers_;
  std::vector<double> trial_f_;
  Controller best_controller_{};
  std::vector<int> post_pending_;
  std::size_t post_next_ = 0;
  long post_finished_ = 0, post_committed_ = 0;
  TrialBatch batch_;
  bool final_written_ = false;
};

std::shared_ptr<Job> makeJob(Pool& pool, long id, ExperimentSpec spec) {
  if (spec.evolution) return std::make_shared<EvolutionJob>(pool, id, std::move(spec));
  return std::make_shared<SweepJob>(pool, id, std::move(spec));
}

}  // namespace

Pool::Pool(Storage& storage, PoolOptions options) : storage_(storage), options_(options) {
  options_.workers = std::max(1, options_.workers);
  options_.max_running = std::max(1, options_.max_running);
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this, i] { workerLoop(i); });
}

Pool::~Pool() { shutdown(); }

ControllerLookup Pool::controllerLookup() {
  return [this](const std::string& name) -> std::optional<Controller> {
    if (auto c = storage_.controller(name)) return c->values;
    return std::nullopt;
  };
}

long Pool::submit(const json& spec_json) {
  ExperimentSpec spec = parseSpec(spec_json, controllerLookup());
  // resuming parses the resolved spec: it must give the same experiment
  if (parseSpec(spec.resolved, controllerLookup()).resolved != spec.resolved)
    throw std::logic_error("internal error: the resolved spec does not parse back to itself");
  const Estimate est = estimate(spec, options_.workers);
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
  std::lock_guard<std::mutex> lock(mutex_);
  if (activeLocked(id)) return;
  std::optional<ExperimentClaim> claim = storage_.claim(id);
  if (!claim)
    throw RunElsewhere("experiment " + std::to_string(id) + " is being run by another process on " + storage_.path());
  auto job = makeJob(*this, id, std::move(spec));
  job->claim = std::move(*claim);
  if (row->status != Status::kQueued) storage_.setStatus(id, Status::kQueued);
  waiting_.push_back(job);
  startQueued();
}

int Pool::resumeUnfinished() {
  int n = 0;
  for (long id : storage_.unfinished()) {
    try {
      resume(id);
      ++n;
    } catch (const RunElsewhere&) {
      // its process goes on with it; it stays out of this pool
    }
  }
  return n;
}

bool Pool::isActive(long id) {
  std::lock_guard<std::mutex> lock(mutex_);
  return activeLocked(id);
}

bool Pool::activeLocked(long id) {
  for (const auto& j : running_)
    if (j->id() == id) return true;
  for (const auto& j : waiting_)
    if (j->id() == id) return true;
  return false;
}

void Pool::startQueued() {
  while (!stopping_ && static_cast<int>(running_.size()) < options_.max_running && !waiting_.empty()) {
    std::shared_ptr<Job> job = waiting_.front();
    waiting_.pop_front();
    try {
      job->load();
      storage_.setStatus(job->id(), Status::kRunning);
    } catch (const std::exception& e) {
      storage_.setStatus(job->id(), Status::kFailed, e.what());
      emit(Event{Event::Type::kStatus, job->id(), Status::kFailed, 0, 0, json(e.what())});
      done_cv_.notify_all();
      continue;
    }
    running_.push_back(job);
    emit(Event{Event::Type::kStatus, job->id(), Status::kRunning, 0, 0, nullptr});
    if (job->complete()) finished(job.get());
  }
  work_cv_.notify_all();
}

// Under mutex_: a job has no task in flight and is complete, cancelled or failed.
void Pool::finished(Job* job) {
  std::shared_ptr<Job> keep;
  for (auto it = running_.begin(); it != running_.end(); ++it)
    if (it->get() == job) {
      keep = *it;
      running_.erase(it);
      break;
    }
  if (!keep) return;
  Status status = Status::kDone;
  std::string error = job->error();
  try {
    job->flush();
  } catch (const std::exception& e) {
    if (error.empty()) error = std::string("storage: ") + e.what();
  }
  if (!error.empty()) status = Status::kFailed;
  else if (job->cancelled()) status = Status::kCancelled;
  else if (!job->complete()) {
    status = Status::kFailed;
    error = "internal error: no task left but the experiment is not complete";
  }
  try {
    storage_.setStatus(job->id(), status, error);
  } catch (const std::exception&) {
    // the database is gone; the next start resumes from what was committed
  }
  emit(Event{Event::Type::kStatus, job->id(), status, 0, 0, error.empty() ? json(nullptr) : json(error)});
  done_cv_.notify_all();
  startQueued();
}

bool Pool::cancel(long id) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = waiting_.begin(); it != waiting_.end(); ++it)
    if ((*it)->id() == id) {
      waiting_.erase(it);
      storage_.setStatus(id, Status::kCancelled);
      emit(Event{Event::Type::kStatus, id, Status::kCancelled, 0, 0, nullptr});
      done_cv_.notify_all();
      return true;
    }
  for (const auto& job : running_)
    if (job->id() == id) {
      job->requestCancel();
      if (job->in_flight == 0) finished(job.get());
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

int Pool::subscribe(Listener listener) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  listeners_[next_listener_] = std::move(listener);
  return next_listener_++;
}

void Pool::unsubscribe(int token) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  listeners_.erase(token);
}

void Pool::emit(const Event& e) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  for (auto& [token, l] : listeners_) l(e);
}

void Pool::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
    for (const auto& job : running_) job->requestStop();
  }
  work_cv_.notify_all();
  done_cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
  // commit what finished; the experiments stay 'running' and resume at the next start
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& job : running_) {
    try {
      job->flush();
    } catch (const std::exception&) {
    }
  }
  running_.clear();
  waiting_.clear();
}

Pool::Stats Pool::stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  Stats s;
  s.queued = static_cast<long>(waiting_.size());
  s.running = static_cast<long>(running_.size());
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

void Pool::workerLoop(int worker) {
  // Linux: niceness is per thread
  if (options_.worker_nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.worker_nice);
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    // round robin over the running experiments: the next one with a task
    std::shared_ptr<Job> job;
    std::optional<Task> task;
    if (!stopping_) {
      for (std::size_t k = 0; k < running_.size() && !task; ++k) {
        std::shared_ptr<Job>& candidate = running_[(cursor_ + k) % running_.size()];
        try {
          task = candidate->next();
        } catch (const std::exception& e) {
          candidate->fail(e.what());
        }
        if (task) {
          job = candidate;
          cursor_ = (cursor_ + k + 1) % running_.size();
        } else if (candidate->in_flight == 0 && (candidate->stopRequested() || candidate->complete())) {
          finished(candidate.get());
          k = static_cast<std::size_t>(-1);  // running_ changed: scan again
          if (running_.empty()) break;
        }
      }
    }
    if (!task) {
      if (stopping_) return;
      work_cv_.wait(lock);
      continue;
    }
    ++job->in_flight;
    lock.unlock();

    // run the trial; a cancel or shutdown stops it within a simulated second
    try {
      const StopPredicate stop = [&] { return job->stopRequested(); };
      TrialResult r = options_.run_trial ? options_.run_trial(worker, *task->world, task->setup, stop)
                                         : runTrial(*task->world, task->setup, stop);
      if (!r.cancelled) {
        trials_done_.fetch_add(1);
        job->complete(*task, std::move(r));
      }
    } catch (const std::exception& e) {
      job->fail(e.what());
    }

    lock.lock();
    recent_.push_back(Clock::now());
    if (recent_.size() > 100000) recent_.pop_front();
    --job->in_flight;
    if (job->in_flight == 0 && !stopping_ && (job->stopRequested() || job->complete())) finished(job.get());
    work_cv_.notify_all();  // a barrier may have opened
  }
}

}  // namespace herdlab::jobs
