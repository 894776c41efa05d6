#include "herdlab/jobs/running/pool.h"

#include "herdlab/jobs/estimate/cost_model.h"

#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <set>
#include <type_traits>

#include "herdlab/jobs/evolution/cmaes_json.h"
#include "herdlab/jobs/evolution/evolution.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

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
  virtual void complete(const Task& task, TrialResult&& result) = 0;
  // Whether every task is done and committed (under the pool's mutex: reads atomics only).
  virtual bool complete() const = 0;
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

struct TrialColumns {
  std::vector<double> success, fitness;
  std::vector<std::optional<double>> completion;
};

TrialColumns columnsOf(const std::vector<TrialRow>& trials) {
  TrialColumns c;
  for (const TrialRow& t : trials) {
    c.success.push_back(t.success);
    c.fitness.push_back(t.fitness);
    c.completion.push_back(t.completion_time);
  }
  return c;
}

CellStats statsOf(const std::vector<TrialRow>& trials) {
  const TrialColumns c = columnsOf(trials);
  return cellStats(c.success, c.completion, c.fitness);
}

PostEvaluation postOf(const std::vector<TrialRow>& trials) {
  const TrialColumns c = columnsOf(trials);
  return postEvaluation(c.success, c.completion, c.fitness);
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
  // A queued experiment holds no cells (a large sweep's are tens of MB): they are made
  // again from its stored spec when it starts.
  SweepJob(Pool& pool, long id, ExperimentSpec spec) : Job(pool, id, std::move(spec)) { std::vector<Cell>().swap(spec_.cells); }

  void load() override {
    if (spec_.cells.empty()) {
      const std::optional<ExperimentRow> row = retrying([&] { return storage().experiment(id_); });
      if (!row) throw std::runtime_error("experiment " + std::to_string(id_) + " is no longer stored");
      spec_.cells = parseSpec(row->resolved, pool_.controllerLookup()).cells;
    }
    // what is committed, as one bit per trial of the cells partly done: the job holds no
    // list of its trials, whatever its size
    const int cells = static_cast<int>(spec_.cells.size());
    retrying([&] {
      remaining_per_cell_.assign(spec_.cells.size(), spec_.trials);
      committed_in_.clear();
      long committed = 0;
      storage().forEachCommittedTrial(id_, [&](int cell, int trial) {
        if (cell < 0 || cell >= cells || trial < 0 || trial >= spec_.trials) return;
        std::vector<bool>& bits = committed_in_[cell];
        if (bits.empty()) bits.assign(static_cast<std::size_t>(spec_.trials), false);
        if (bits[trial]) return;
        bits[trial] = true;
        --remaining_per_cell_[cell];
        ++committed;
      });
      committed_ = committed;
    });
    skip_cell_.assign(spec_.cells.size(), false);
    for (auto it = committed_in_.begin(); it != committed_in_.end();) {
      if (remaining_per_cell_[it->first] > 0) {
        ++it;
        continue;
      }
      skip_cell_[it->first] = true;  // done: skipped whole
      it = committed_in_.erase(it);
    }
    to_run_ = spec_.totalTrials() - committed_.load();
    // cells complete before this process (e.g. killed before their aggregates)
    const auto stored = retrying([&] { return storage().cells(id_); });
    std::set<int> have;
    for (const CellRow& c : stored) have.insert(c.cell);
    for (const Cell& c : spec_.cells)
      if (remaining_per_cell_[c.index] == 0 && !have.count(c.index)) writeCell(c.index);
  }

  std::optional<Task> next() override {
    if (stopRequested()) return std::nullopt;
    // the next trial in (cell, trial) order that was not committed when loaded
    int cell = -1, trial = -1;
    while (next_cell_ < static_cast<int>(spec_.cells.size())) {
      if (skip_cell_[next_cell_] || next_trial_ >= spec_.trials) {
        ++next_cell_, next_trial_ = 0;
        continue;
      }
      const int t = next_trial_++;
      const auto partly = committed_in_.find(next_cell_);
      if (partly != committed_in_.end() && partly->second[t]) continue;
      cell = next_cell_, trial = t;
      break;
    }
    if (cell < 0) return std::nullopt;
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
    {
      std::lock_guard<std::mutex> lock(mutex_);
      batch_.add(rowOf(task, r));
      ++finished_;
      if (batch_.due(options()) || finished_ == to_run_) queueBatch();
    }
    commitQueued();
  }

  bool complete() const override { return committed_.load() == spec_.totalTrials(); }

  void flush() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queueBatch();
    }
    commitQueued();
  }

 private:
  // under mutex_: the batch, to be committed with the aggregates of the cells it completes
  void queueBatch() {
    if (batch_.empty()) return;
    queueWrite([this, rows = batch_.take()] {
      const long done = committed_.load() + static_cast<long>(rows.size());
      retrying([&] { storage().commitTrials(id_, rows, done); });
      committed_ = done;
      for (const TrialRow& row : rows)
        if (--remaining_per_cell_[row.cell] == 0) writeCell(row.cell);
      progress(done);
    });
  }

  void writeCell(int cell) {
    CellRow c;
    c.cell = cell;
    c.vars = cellVars(spec_.cells[cell]);
    retrying([&] {
      c.stats = statsOf(storage().trials(id_, cell));
      storage().putCell(id_, c);
    });
  }

  // set by load(): cells done when loaded, the committed trials of cells partly done, and
  // how many trials were left to run
  std::vector<bool> skip_cell_;
  std::map<int, std::vector<bool>> committed_in_;
  long to_run_ = 0;
  int next_cell_ = 0, next_trial_ = 0;  // the next to hand out; guarded by the pool's mutex_
  std::vector<int> remaining_per_cell_;       // the committing thread's (load() sets it first)
  // written by the committing thread; atomic, so that the scheduler reads it without waiting for a commit
  std::atomic<long> committed_{0};
  long finished_ = 0;  // guarded by mutex_
  TrialBatch batch_;   // guarded by mutex_
};

// evolution: runs in order; each run's generations in order, each generation's
// lambda x trials trials over all workers; then the run's post-evaluation. Every field
// is guarded by mutex_ (final_written_ is atomic: the scheduler reads it). What goes to
// storage is queued (queueWrite) with copies of what it writes, and committed in order
// after mutex_ is released.
// The one evolution engine (herdlab run, serve and evolve): per run, generations of
// lambda x trials ratings (a barrier each), the mean rated every evaluate_every
// generations, the top candidates re-rated (selection reevaluate), then the choice's
// post-evaluation, whose trials are stored. A generation is committed with the CMA-ES
// state (and the run's best-rated candidates) after it and its rating of the mean, so a
// resumed run goes on from the last one committed exactly as if it had not stopped.
class EvolutionJob : public Job {
 public:
  EvolutionJob(Pool& pool, long id, ExperimentSpec spec)
      : Job(pool, id, std::move(spec)), study_(spec_.evolution->config), cfg_(study_.config()) {}

  void load() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const RunRow& r : retrying([&] { return storage().runs(id_); })) {
        runs_done_.push_back(r.outcome);
        run_ = std::max(run_, r.run + 1);
      }
      if (run_ < cfg_.runs) {
        std::optional<CmaesState> resume;
        std::vector<RatedCandidate> top;
        if (auto g = retrying([&] { return storage().lastGeneration(id_, run_); })) {
          resume = cmaesStateFromJson(g->state);
          top = ratedCandidatesFromJson(g->state.value("top", json()));
        }
        startRun(resume, std::move(top), retrying([&] { return storage().trials(id_, run_); }));
      } else {
        writeFinal();  // killed after the last run, before the final controller
      }
      updateTotal();  // (killed before the total was stored)
    }
    commitQueued();
  }

  std::optional<Task> next() override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopRequested() || run_ >= cfg_.runs) return std::nullopt;
    Task out;
    out.cell = run_;
    out.epoch = epoch_;
    out.world = &cfg_.world;
    if (phase_ == Phase::kPost) {
      if (post_next_ >= post_pending_.size()) return std::nullopt;
      out.trial = post_pending_[post_next_++];
      out.setup = study_.postTrial(run_, out.trial, chosen_controller_);
      return out;
    }
    if (phase_ == Phase::kGeneration && !asked_) ask();
    if (handed_ >= batch_size_) return std::nullopt;  // barrier: wait for the batch
    out.trial = handed_++;
    out.generation = true;
    out.setup = batchTrial(out.trial);
    return out;
  }

  void complete(const Task& task, TrialResult&& r) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (task.epoch != epoch_) return;  // stale (cannot happen: barriers)
      if (task.generation) {
        batch_[static_cast<std::size_t>(task.trial)] = {r.metrics.fitness, r.metrics.success};
        if (++finished_ == batch_size_) batchDone();
      } else {
        const TrialRow row = rowOf(task, r);
        post_batch_.add(row);
        post_rows_.push_back(row);
        ++post_finished_;
        if (post_batch_.due(options()) || post_finished_ == static_cast<long>(post_pending_.size())) queuePostBatch();
        if (post_committed_ == cfg_.post_evaluations) finishRun();
      }
    }
    commitQueued();
  }

  bool complete() const override { return final_written_.load(); }

  void flush() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queuePostBatch();
    }
    commitQueued();
  }

 private:
  // kGeneration, kMean and kReevaluate are batches of trials that are not stored (a
  // barrier each); kPost's trials are stored
  enum class Phase { kGeneration, kMean, kReevaluate, kPost };

  // the trials counted as done for a run that completed `generations` generations,
  // re-rated `reevaluated` candidates and stored `post` post-evaluation trials
  long runTrials(int generations, std::size_t reevaluated, long post) const {
    return static_cast<long>(generations) * cfg_.population * cfg_.trials + cfg_.meanEvaluationTrials(generations) +
           static_cast<long>(reevaluated) * cfg_.reevaluate_trials + post;
  }

  static std::size_t reevaluatedOf(const json& run) {
    const auto chosen = run.find("chosen");
    return chosen != run.end() && chosen->contains("reevaluated") ? chosen->at("reevaluated").size() : 0;
  }

  long trialsDone() const {
    long done = 0;
    for (const json& r : runs_done_) done += runTrials(r["generations"].get<int>(), reevaluatedOf(r), r["post_evaluation"]["trials"].get<long>());
    if (run_ < cfg_.runs && es_)
      done += runTrials(es_->state().generation, phase_ == Phase::kPost ? choice_.reevaluated.size() : 0, post_committed_);
    return done;
  }

  // Under mutex_: the trials the study will have run. The spec counts every run to its
  // last generation; a run that CMA-ES stopped early (tol_fun, ...) runs only its own
  // generations, and its reevaluation re-rates the candidates it kept.
  long expectedTotal() const {
    long total = 0;
    for (const json& r : runs_done_) total += runTrials(r["generations"].get<int>(), reevaluatedOf(r), cfg_.post_evaluations);
    long rest = cfg_.runs - static_cast<long>(runs_done_.size());
    if (run_ < cfg_.runs && es_ && es_->stopped()) {
      total += runTrials(es_->state().generation, cfg_.selection == Selection::kReevaluate ? top_.size() : 0, cfg_.post_evaluations);
      --rest;
    }
    return total + rest * cfg_.trialsPerRun();
  }

  // Under mutex_: after a run stopped early, the experiment's total is what will be run,
  // stored and streamed, so that its progress ends at 100 % (it ended "done" at 65 %)
  void updateTotal() {
    const long total = expectedTotal();
    if (total_.exchange(total) == total) return;
    queueWrite([this, total] { retrying([&] { storage().setTrialsTotal(id_, total); }); });
  }

  void startBatch(Phase phase, int size) {
    phase_ = phase;
    batch_size_ = size;
    handed_ = finished_ = 0;
    asked_ = false;
    batch_.assign(static_cast<std::size_t>(size), {0.0, 0.0});
    ++epoch_;
  }

  TrialSetup batchTrial(int i) const {
    switch (phase_) {
      case Phase::kGeneration:
        return study_.evaluationTrial(run_, es_->state().generation, i / cfg_.trials, i % cfg_.trials,
                                      controllers_[static_cast<std::size_t>(i / cfg_.trials)]);
      case Phase::kMean:
        return study_.meanTrial(run_, pending_->generation, i, *pending_->mean_values);
      case Phase::kReevaluate:
        return study_.reevaluationTrial(run_, i % cfg_.reevaluate_trials,
                                        controllers_[static_cast<std::size_t>(i / cfg_.reevaluate_trials)]);
      case Phase::kPost:
        break;
    }
    throw std::logic_error("internal error: a post-evaluation trial is not part of a batch");
  }

  void batchDone() {
    if (phase_ == Phase::kGeneration) {
      tell();
    } else if (phase_ == Phase::kMean) {
      MeanEvaluation m{batch_size_, 0, 0};
      for (const auto& [f, s] : batch_) {
        m.mean_fitness += f;
        m.mean_success += s;
      }
      m.mean_fitness /= batch_size_;
      m.mean_success /= batch_size_;
      pending_->mean_evaluation = m;
      commitGeneration();
    } else {
      choice_ = study_.reevaluationChoice(top_, batch_);
      startPost(std::move(stored_post_));
    }
  }

  // a run from scratch or from its last committed generation (`post`: its stored
  // post-evaluation trials, if it got that far)
  void startRun(const std::optional<CmaesState>& resume, std::vector<RatedCandidate> top, std::vector<TrialRow> post = {}) {
    es_.emplace(study_.startRun(run_, resume));
    top_ = std::move(top);
    if (es_->stopped()) choose(std::move(post));
    else startBatch(Phase::kGeneration, cfg_.population * cfg_.trials);
  }

  void ask() {
    candidates_ = es_->ask();
    controllers_.resize(candidates_.size());
    for (std::size_t c = 0; c < candidates_.size(); ++c) controllers_[c] = controllerFromGenotype(genotypeOf(candidates_[c]));
    asked_ = true;
  }

  void tell() {
    std::vector<double> trial_f(batch_.size());
    for (std::size_t i = 0; i < batch_.size(); ++i) trial_f[i] = batch_[i].first;
    const std::vector<double> f = study_.candidateFitness(trial_f);
    const int keep = cfg_.selection == Selection::kReevaluate ? cfg_.reevaluate_top : 1;
    keepBest(top_, es_->state().generation + 1, candidates_, f, keep);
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
    row.mean_values = controllerFromGenotype(genotypeOf(es_->state().mean));
    row.state = cmaesStateToJson(*rep.state);
    row.state["top"] = ratedCandidatesToJson(top_);
    pending_ = std::move(row);
    if (cfg_.evaluatesMeanAfter(pending_->generation)) startBatch(Phase::kMean, cfg_.evaluate_trials);
    else commitGeneration();
  }

  void commitGeneration() {
    GenerationRow row = std::move(*pending_);
    pending_.reset();
    Event e;
    e.type = Event::Type::kGeneration;
    e.experiment = id_;
    e.status = Status::kRunning;
    e.done = trialsDone();
    if (es_->stopped()) updateTotal();
    e.total = total_.load();
    e.data = generationToJson(row);
    queueWrite([this, row = std::move(row), e = std::move(e)] {
      retrying([&] { storage().commitGeneration(id_, row, e.done); });
      emitEvent(e);
      progress(e.done);
    });
    if (es_->stopped()) choose({});
    else startBatch(Phase::kGeneration, cfg_.population * cfg_.trials);
  }

  // the run has ended its generations: what it post-evaluates (`stored`: its
  // post-evaluation trials committed before, when resumed)
  void choose(std::vector<TrialRow> stored) {
    choice_ = RunChoice{};
    choice_.method = cfg_.selection;
    if (cfg_.selection == Selection::kMean) {
      choice_.genotype = genotypeOf(es_->state().mean);
    } else if (cfg_.selection == Selection::kReevaluate && !top_.empty()) {
      controllers_.clear();
      for (const RatedCandidate& c : top_) controllers_.push_back(controllerFromGenotype(c.genotype));
      stored_post_ = std::move(stored);
      startBatch(Phase::kReevaluate, static_cast<int>(top_.size()) * cfg_.reevaluate_trials);
      return;
    } else {
      // best-ever (and reevaluate of a run resumed from a state without its candidates)
      choice_.method = Selection::kBestEver;
      choice_.genotype = genotypeOf(es_->state().best_x);
      if (!top_.empty() && top_.front().fitness == es_->state().best_f) choice_.candidate = top_.front();
    }
    startPost(std::move(stored));
  }

  void startPost(std::vector<TrialRow> stored) {
    phase_ = Phase::kPost;
    ++epoch_;
    chosen_controller_ = controllerFromGenotype(choice_.genotype);
    std::set<int> have;
    for (const TrialRow& t : stored) have.insert(t.trial);
    post_rows_ = std::move(stored);
    post_pending_.clear();
    for (int t = 0; t < cfg_.post_evaluations; ++t)
      if (!have.count(t)) post_pending_.push_back(t);
    post_committed_ = static_cast<long>(have.size());
    post_next_ = 0;
    post_finished_ = 0;
    if (post_committed_ == cfg_.post_evaluations) finishRun();
  }

  void queuePostBatch() {
    if (post_batch_.empty()) return;
    std::vector<TrialRow> rows = post_batch_.take();
    post_committed_ += static_cast<long>(rows.size());
    queueWrite([this, rows = std::move(rows), done = trialsDone()] {
      retrying([&] { storage().commitTrials(id_, rows, done); });
      progress(done);
    });
  }

  void finishRun() {
    // the run's post-evaluation trials in (trial) order, as storage lists them
    std::sort(post_rows_.begin(), post_rows_.end(), [](const TrialRow& a, const TrialRow& b) { return a.trial < b.trial; });
    const RunOutcome out = EvolutionStudy::outcome(run_, *es_, choice_, postOf(post_rows_));
    const json j = runOutcomeToJson(out);
    queueWrite([this, r = RunRow{run_, j}] { retrying([&] { storage().commitRun(id_, r); }); });
    runs_done_.push_back(j);
    ++run_;
    post_committed_ = 0;
    post_rows_.clear();
    if (run_ < cfg_.runs) startRun(std::nullopt, {});
    else writeFinal();
  }

  void writeFinal() {
    // the run whose choice has the lowest post-evaluated mean F (EvolutionStudy::selectFinal)
    const std::vector<RunOutcome> outcomes = storedOutcomes(runs_done_);
    const int best = EvolutionStudy::selectFinal(outcomes);
    std::string name = spec_.evolution->controller_name;
    if (name.empty()) name = "evolved-" + std::to_string(id_);
    ControllerRow c{name, outcomes[best].best, "evolved", id_,
                    "evolved by experiment " + std::to_string(id_) + " (" + spec_.name + "), run " +
                        std::to_string(outcomes[best].run),
                    ""};
    queueWrite([this, c, name, run = outcomes[best].run]() mutable {
      if (!retrying([&] { return storage().addController(c); })) {
        // the name is taken (e.g. a rerun): keep the first, save this one under its id
        const auto existing = retrying([&] { return storage().controller(name); });
        if (!existing || existing->experiment_id != id_) {
          c.name = name + "-" + std::to_string(id_);
          retrying([&] { return storage().addController(c); });
        }
      }
      retrying([&] {
        storage().setSummary(id_, {{"final_controller", {{"name", c.name}, {"values", c.values}, {"run", run}}}});
      });
      final_written_ = true;
    });
  }

  const EvolutionStudy study_;
  const EvolutionConfig& cfg_;
  std::vector<json> runs_done_;
  int run_ = 0;
  Phase phase_ = Phase::kGeneration;
  std::optional<Cmaes> es_;
  std::uint64_t epoch_ = 0;
  // the batch being rated (kGeneration, kMean, kReevaluate): (fitness, success) per trial
  int batch_size_ = 0, handed_ = 0, finished_ = 0;
  bool asked_ = false;
  std::vector<std::pair<double, double>> batch_;
  std::vector<Eigen::VectorXd> candidates_;  // the generation's
  std::vector<Controller> controllers_;      // the generation's candidates, or the re-rated ones
  std::optional<GenerationRow> pending_;     // told, waiting for its rating of the mean
  std::vector<RatedCandidate> top_;          // the run's best-rated candidates
  RunChoice choice_;
  std::vector<TrialRow> stored_post_;        // kept through the re-rating of a resumed run
  Controller chosen_controller_{};
  std::vector<int> post_pending_;
  std::size_t post_next_ = 0;
  long post_finished_ = 0;
  long post_committed_ = 0;          // queued for commit (committed before anything queued after them)
  std::vector<TrialRow> post_rows_;  // the current run's post-evaluation trials, stored and new
  TrialBatch post_batch_;
  std::atomic<bool> final_written_{false};  // set by the last write (the committing thread)
};

// Set when a job's memory is freed: Pool::releaseFreedMemory gives it back to the system
// (a large spec's cells are many small allocations, which the allocator would otherwise
// keep). Not done here: the last reference may go under the pool's lock.
std::atomic<bool> job_freed{false};

void deleteJob(Job* job) {
  delete job;
  job_freed = true;
}

std::shared_ptr<Job> makeJob(Pool& pool, long id, ExperimentSpec spec) {
  if (spec.evolution) return std::shared_ptr<Job>(new EvolutionJob(pool, id, std::move(spec)), deleteJob);
  return std::shared_ptr<Job>(new SweepJob(pool, id, std::move(spec)), deleteJob);
}

}  // namespace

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
    current = std::make_shared<const CostModel>(costModelFor(storage_).calibration());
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
  if (!job_freed.exchange(false)) return;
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
  else if (!job->complete()) {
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

void Pool::workerLoop(int worker) {
  // Linux: niceness is per thread
  if (options_.worker_nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.worker_nice);
  auto run = [&](const WorldConfig& world, const TrialSetup& setup, const StopPredicate& stop) {
    return options_.run_trial ? options_.run_trial(worker, world, setup, stop) : runTrial(world, setup, stop);
  };
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (stopping_) return;

    // 1. experiments to start (or queued ones cancelled before they started): their
    // storage is read and written here, without the lock
    auto cancelled = std::find_if(waiting_.begin(), waiting_.end(), [](const auto& j) { return j->cancelled(); });
    if (cancelled != waiting_.end()) {
      const std::shared_ptr<Job> job = takeForFinishLocked(*cancelled);
      lock.unlock();
      finishJob(job);
      lock.lock();
      continue;
    }
    if (!waiting_.empty() && static_cast<int>(running_.size() + starting_.size()) < options_.max_running) {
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
        job->fail(failureMessage(e));  // finished (failed) below, like any failed experiment
      }
      if (started) emit(Event{Event::Type::kStatus, job->id(), Status::kRunning, 0, 0, nullptr});
      lock.lock();
      starting_.erase(std::find(starting_.begin(), starting_.end(), job));
      if (started) running_.push_back(job);
      done_cv_.notify_all();
      continue;
    }

    // 2. trials someone waits for, ahead of the experiments'
    if (!requests_.empty()) {
      const std::shared_ptr<TrialRequest> req = requests_.front();
      const std::size_t i = req->next++;
      if (req->next == req->setups->size()) requests_.pop_front();
      ++req->in_flight;
      lock.unlock();
      TrialResult r;
      std::exception_ptr error;
      try {
        r = run(*req->world, (*req->setups)[i], [&] { return req->abandoned.load() || shutting_down_.load(); });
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
      continue;
    }

    // 3. round robin over the running experiments: the next one with a task; one that
    // has ended (nothing in flight) is finished instead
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
      if (candidate->in_flight == 0 && (candidate->stopRequested() || candidate->complete())) {
        ended = takeForFinishLocked(candidate);
        break;
      }
    }
    if (ended) {
      lock.unlock();
      finishJob(ended);
      lock.lock();
      continue;
    }
    if (!task) {
      work_cv_.wait(lock);
      continue;
    }
    ++job->in_flight;
    lock.unlock();

    // run the trial; a cancel or shutdown stops it within a simulated second
    try {
      const StopPredicate stop = [&] { return job->stopRequested(); };
      // its CPU time against the calibrated model (runTrial's own, on this thread)
      const std::shared_ptr<const CostModel> calibrated = options_.run_trial ? nullptr : calibratedModel();
      const double cpu0 = calibrated ? threadCpuSeconds() : 0;
      TrialResult r = run(*task->world, task->setup, stop);
      if (!r.cancelled) {
        if (calibrated) job->observeCost(*task, threadCpuSeconds() - cpu0, *calibrated);
        trials_done_.fetch_add(1);
        job->complete(*task, std::move(r));  // commits what is due, without the lock
      }
    } catch (const std::exception& e) {
      job->fail(failureMessage(e));
    }

    lock.lock();
    recent_.push_back(Clock::now());
    if (recent_.size() > 100000) recent_.pop_front();
    --job->in_flight;
    work_cv_.notify_all();  // a barrier may have opened, or the job has ended
  }
}

}  // namespace herdlab::jobs
