// The evolution study of docs/model.md §6: `runs` independent CMA-ES runs on one scenario, each
// candidate's fitness the mean F over `trials` fresh trials; each run's choice (its best
// rated candidate, its distribution mean, or the best of its top candidates re-rated on
// fresh trials) post-evaluated, and the run whose choice post-evaluates lowest gives the
// final controller. This header holds the study's pieces (seeds, trial setups, the
// arithmetic of a generation); the one engine that runs them is the job pool's
// EvolutionJob (jobs/running/pool.cpp), for herdlab run, serve and evolve alike.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/spec/evolution_params.h"
#include "herdlab/jobs/stats/stats.h"
#include "herdlab/simcore/cmaes.h"
#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using Genotype = std::array<double, 8>;
Genotype genotypeOf(const Eigen::VectorXd& x);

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
  // 95 % intervals: Wilson for mean success, percentile bootstrap for mean F
  double success_low = 0, success_high = 0, fitness_low = 0, fitness_high = 0;
};
// The post-evaluation of these trials' outcomes (intervals included).
PostEvaluation postEvaluation(const std::vector<double>& success, const std::vector<std::optional<double>>& completion,
                              const std::vector<double>& fitness);

// A candidate as rated during a run: generation (1-based), index in it, mean F.
struct RatedCandidate {
  int generation = 0, candidate = 0;
  double fitness = 0;
  Genotype genotype{};
};
// Adds a generation's candidates to `top` (kept sorted, best first; ties: the earlier
// one), keeping at most `keep`.
void keepBest(std::vector<RatedCandidate>& top, int generation, const std::vector<Eigen::VectorXd>& x,
              const std::vector<double>& f, int keep);

// A top candidate re-rated on fresh trials (selection reevaluate).
struct Reevaluated {
  RatedCandidate candidate;
  double mean_fitness = 0, mean_success = 0;
};

// What a run chose, and how.
struct RunChoice {
  Selection method = Selection::kBestEver;
  Genotype genotype{};
  std::optional<RatedCandidate> candidate;  // none for the mean (or a best-ever from an older state)
  std::vector<Reevaluated> reevaluated;     // selection reevaluate
};

struct RunOutcome {
  int run = 0;
  int generations = 0;  // completed
  StopReason stop = StopReason::kNone;
  Controller best{};        // the best-rated candidate of the run
  Genotype best_genotype{};
  double best_fitness = 0;  // as evaluated during the evolution
  RunChoice choice;
  PostEvaluation post;      // of the choice
};

class EvolutionStudy {
 public:
  // Throws ValidationError if config.validate() finds problems.
  explicit EvolutionStudy(EvolutionConfig config);
  const EvolutionConfig& config() const { return cfg_; }

  // The index of the run whose choice has the lowest post-evaluated mean F (first on ties;
  // with no post-evaluation, the lowest rating during evolution).
  static int selectFinal(const std::vector<RunOutcome>& runs);

  // The pieces of a run: its CMA-ES (fresh or resumed), the trial setups, the candidates'
  // fitness, the report after tell(), the re-rating's choice, and the outcome.
  Cmaes startRun(int run, const std::optional<CmaesState>& resume) const;
  TrialSetup evaluationTrial(int run, int generation, int candidate, int trial, const Controller& c) const;
  TrialSetup meanTrial(int run, int generation, int trial, const Controller& c) const;
  TrialSetup reevaluationTrial(int run, int trial, const Controller& c) const;
  TrialSetup postTrial(int run, int trial, const Controller& c) const;
  // trial_f[c * trials + t] -> the mean over each candidate's trials
  std::vector<double> candidateFitness(const std::vector<double>& trial_f) const;
  static GenerationReport report(int run, const Cmaes& es, const std::vector<double>& f);
  // selection reevaluate: `metrics[k * reevaluate_trials + t]` (fitness, success) of top[k]
  // -> each candidate's re-rating, the lowest mean F chosen (ties: the better first rating)
  RunChoice reevaluationChoice(const std::vector<RatedCandidate>& top,
                               const std::vector<std::pair<double, double>>& metrics) const;
  static RunOutcome outcome(int run, const Cmaes& es, RunChoice choice, PostEvaluation post);

  // Seeds (docs/model.md §8): an evaluation trial from (seed, run, generation, candidate,
  // trial), a rating of the mean from (seed, "mean", run, generation, trial), a re-rating
  // trial from (seed, "reev", run, trial) (the same trials for every re-rated candidate),
  // a post-evaluation trial from (seed, "post", run, trial), a run's CMA-ES from (seed, run).
  std::uint64_t evaluationSeed(int run, int generation, int candidate, int trial) const;
  std::uint64_t meanEvaluationSeed(int run, int generation, int trial) const;
  std::uint64_t reevaluationSeed(int run, int trial) const;
  std::uint64_t postEvaluationSeed(int run, int trial) const;
  std::uint64_t optimiserSeed(int run) const;

 private:
  EvolutionConfig cfg_;
};

}  // namespace herdlab::jobs
