// The evolution kind's job: the one evolution engine.
#include <algorithm>
#include <map>

#include "herdlab/jobs/evolution/cmaes_json.h"
#include "herdlab/jobs/evolution/evolution_json.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/simcore/rng.h"
#include "job.h"

namespace herdlab::jobs {
namespace {

using nlohmann::json;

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

  void trialDone(const Task& task, TrialResult&& r) override {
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

  bool allDone() const override { return final_written_.load(); }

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

}  // namespace

std::shared_ptr<Job> makeEvolutionJob(Pool& pool, long id, ExperimentSpec spec) {
  return std::shared_ptr<Job>(new EvolutionJob(pool, id, std::move(spec)), deleteJob);
}

}  // namespace herdlab::jobs
