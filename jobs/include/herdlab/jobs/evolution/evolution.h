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

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/jobs/results/stats.h"
#include "herdlab/simcore/cmaes.h"
#include "herdlab/simcore/config.h"
#include "herdlab/simcore/controller.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {

using Genotype = std::array<double, 8>;
Genotype genotypeOf(const Eigen::VectorXd& x);

// How a run's final candidate is chosen (docs/model.md §6.4).
enum class Selection {
  kBestEver,    // "best-ever": the highest-rated candidate of the run (the published method)
  kMean,        // "mean": the CMA-ES distribution mean at the end of the run
  kReevaluate,  // "reevaluate": the run's reevaluate_top best-rated candidates, each re-rated
                // on reevaluate_trials fresh trials (the same trials for all), the best kept
};
const char* selectionName(Selection s);
bool selectionFromName(const std::string& name, Selection& out);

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
  int post_evaluations = 100;    // fresh trials for each run's choice
  Selection selection = Selection::kBestEver;
  int reevaluate_top = 10;       // selection reevaluate: how many of the best-rated candidates
  int reevaluate_trials = 20;    // ... and on how many fresh trials each is re-rated
  int evaluate_every = 0;        // > 0: every K generations the mean is rated (learning curve)
  int evaluate_trials = 20;      // ... on this many fresh trials
  std::uint64_t seed = 1;

  // Every problem, at "/params/<field>" (and "/world/..." for the world).
  Problems validate() const;
  // Of one run that goes all its generations, and of the whole study.
  long trialsPerRun() const;
  long totalTrials() const;
  double simulatedSeconds() const;
  // Whether the mean is rated after generation g (1-based), and how many of the first g
  // generations had it rated.
  bool evaluatesMeanAfter(int g) const { return evaluate_every > 0 && g % evaluate_every == 0; }
  long meanEvaluationTrials(int g) const {
    return evaluate_every > 0 ? static_cast<long>(g / evaluate_every) * evaluate_trials : 0;
  }
  // the candidates re-rated: reevaluate_top, or all a run rated if it rated fewer
  long reevaluatedCandidates() const {
    return selection == Selection::kReevaluate ? std::min<long>(reevaluate_top, static_cast<long>(generations) * population) : 0;
  }
  long reevaluationTrials() const { return reevaluatedCandidates() * reevaluate_trials; }
};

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
