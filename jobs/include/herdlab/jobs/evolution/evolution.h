// The evolution study of docs/model.md §6: `runs` independent CMA-ES runs on one scenario, each
// candidate's fitness the mean F over `trials` fresh trials, the trials of a generation
// spread over worker threads; the best candidate of each run post-evaluated, and the run
// whose best post-evaluates lowest gives the final controller.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/jobs/results/stats.h"
#include "herdlab/simcore/cmaes.h"
#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using Genotype = std::array<double, 8>;
Genotype genotypeOf(const Eigen::VectorXd& x);

struct EvolutionConfig {
  WorldConfig world{};
  int shepherds = 3;             // m
  int active = 5;                // n_a (scenario combined: 5 + 5)
  int passive = 5;               // n_p
  int generations = 500;         // per run
  int population = 20;           // lambda
  double sigma0 = 0.72;          // initial step size (genotype space, z0 = 0)
  int trials = 20;               // trials per candidate evaluation
  double duration_s = 600.0;     // seconds per evaluation trial
  int runs = 30;                 // independent runs
  int post_evaluations = 100;    // fresh trials for each run's best
  std::uint64_t seed = 1;

  // Every problem, at "/params/<field>" (and "/world/..." for the world).
  Problems validate() const;
  long totalTrials() const;
  double simulatedSeconds() const;
};

// Sets counts from a scenario name of docs/model.md §6 with n elements: active (n_a = n), passive
// (n_p = n), combined (n_a = n_p = n/2, the odd one active). False for an unknown name.
bool applyScenario(const std::string& scenario, int elements, int& active, int& passive);

// What the job system persists, streams and resumes from, after every generation.
struct GenerationReport {
  int run = 0;
  int generation = 0;  // 1 .. generations: the generation just completed
  double best = 0, median = 0, mean = 0;  // of this generation's candidate fitnesses
  double sigma = 0;                       // after this generation's update
  Controller best_so_far{};               // the best candidate ever evaluated in the run
  Genotype best_so_far_genotype{};
  double best_so_far_fitness = 0;
  const CmaesState* state = nullptr;      // the optimiser after this generation
};

struct PostEvaluation {
  int trials = 0;
  CellStats stats;  // success, completion and fitness over the fresh trials
};

struct RunOutcome {
  int run = 0;
  int generations = 0;  // completed
  StopReason stop = StopReason::kNone;
  Controller best{};
  Genotype best_genotype{};
  double best_fitness = 0;  // as evaluated during the evolution
  PostEvaluation post;
};

struct EvolutionResult {
  std::vector<RunOutcome> runs;
  int best_run = -1;         // index into runs: lowest post-evaluated mean F
  Controller final_controller{};
};

using GenerationCallback = std::function<void(const GenerationReport&)>;
// Called from worker threads after every finished trial; must be thread-safe.
using TrialProgress = std::function<void()>;

class EvolutionStudy {
 public:
  // Throws ValidationError if config.validate() finds problems.
  explicit EvolutionStudy(EvolutionConfig config);
  const EvolutionConfig& config() const { return cfg_; }

  // Evolves run `run` on `threads` threads, from scratch or from `resume` (the state after
  // some generation), then post-evaluates its best. `cancel`, if set, stops it between
  // trials (std::runtime_error "cancelled").
  RunOutcome evolveRun(int run, int threads, const GenerationCallback& on_generation = {},
                       const std::optional<CmaesState>& resume = std::nullopt,
                       const TrialProgress& on_trial = {}, const std::atomic<bool>* cancel = nullptr) const;
  // Every run in order, then the final selection.
  EvolutionResult run(int threads, const GenerationCallback& on_generation = {},
                      const std::function<void(const RunOutcome&)>& on_run = {},
                      const TrialProgress& on_trial = {}) const;

  // Post-evaluation of a genotype for run `run` on fresh trials.
  PostEvaluation postEvaluate(int run, const Genotype& z, int threads, const TrialProgress& on_trial = {},
                              const std::atomic<bool>* cancel = nullptr) const;
  // The index of the run whose best has the lowest post-evaluated mean F (first on ties).
  static int selectFinal(const std::vector<RunOutcome>& runs);

  // The pieces of a generation, shared with the job system's asynchronous evolution:
  // the CMA-ES of a run (fresh or resumed), the trial setups, the candidates' fitness,
  // and the report after tell().
  Cmaes startRun(int run, const std::optional<CmaesState>& resume) const;
  TrialSetup evaluationTrial(int run, int generation, int candidate, int trial, const Controller& c) const;
  TrialSetup postTrial(int run, int trial, const Controller& c) const;
  // trial_f[c * trials + t] -> the mean over each candidate's trials
  std::vector<double> candidateFitness(const std::vector<double>& trial_f) const;
  static GenerationReport report(int run, const Cmaes& es, const std::vector<double>& f);
  static RunOutcome outcome(int run, const Cmaes& es, PostEvaluation post);

  // Seeds (docs/model.md §8): an evaluation trial from (seed, run, generation, candidate, trial),
  // a post-evaluation trial from (seed, "post", run, trial), a run's CMA-ES from (seed, run).
  std::uint64_t evaluationSeed(int run, int generation, int candidate, int trial) const;
  std::uint64_t postEvaluationSeed(int run, int trial) const;
  std::uint64_t optimiserSeed(int run) const;

 private:
  EvolutionConfig cfg_;
};

}  // namespace herdlab::jobs
