#include "herdlab/jobs/evolution/evolution.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "herdlab/jobs/stats/compare_stats.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {
namespace {

constexpr std::uint64_t kPostTag = 0x706F7374ULL;   // "post"
constexpr std::uint64_t kCmaesTag = 0x636D6165ULL;  // "cmae"
constexpr std::uint64_t kMeanTag = 0x6D65616EULL;   // "mean"
constexpr std::uint64_t kReevTag = 0x72656576ULL;   // "reev"

Genotype toGenotype(const Eigen::VectorXd& x) { return genotypeOf(x); }

TrialSetup trialFor(const EvolutionConfig& c, const Controller& ctrl, double duration, std::uint64_t seed) {
  return {.shepherds = c.shepherds, .active = c.active, .passive = c.passive, .duration_s = duration,
          .controller = ctrl, .seed = seed};
}

}  // namespace

PostEvaluation postEvaluation(const std::vector<double>& success, const std::vector<std::optional<double>>& completion,
                              const std::vector<double>& fitness) {
  PostEvaluation p;
  p.trials = static_cast<int>(success.size());
  p.stats = cellStats(success, completion, fitness);
  const Interval s = wilsonInterval(p.stats.mean_success, p.trials);
  const Interval f = bootstrapMean(fitness);
  p.success_low = s.low;
  p.success_high = s.high;
  p.fitness_low = f.low;
  p.fitness_high = f.high;
  return p;
}

void keepBest(std::vector<RatedCandidate>& top, int generation, const std::vector<Eigen::VectorXd>& x,
              const std::vector<double>& f, int keep) {
  for (std::size_t c = 0; c < f.size(); ++c) {
    const RatedCandidate r{generation, static_cast<int>(c), f[c], genotypeOf(x[c])};
    // after every candidate at least as good: the earlier one wins a tie
    const auto at = std::upper_bound(top.begin(), top.end(), r.fitness,
                                     [](double v, const RatedCandidate& t) { return v < t.fitness; });
    if (at - top.begin() < keep) top.insert(at, r);
    if (static_cast<int>(top.size()) > keep) top.pop_back();
  }
}

Genotype genotypeOf(const Eigen::VectorXd& x) {
  Genotype z{};
  for (int i = 0; i < 8; ++i) z[i] = x[i];
  return z;
}

EvolutionStudy::EvolutionStudy(EvolutionConfig config) : cfg_(std::move(config)) {
  if (Problems p = cfg_.validate(); !p.empty()) throw ValidationError(std::move(p));
}

std::uint64_t EvolutionStudy::evaluationSeed(int run, int generation, int candidate, int trial) const {
  return deriveSeed(deriveSeed(cfg_.seed, static_cast<std::uint64_t>(run), static_cast<std::uint64_t>(generation)),
                    static_cast<std::uint64_t>(candidate), static_cast<std::uint64_t>(trial));
}

std::uint64_t EvolutionStudy::meanEvaluationSeed(int run, int generation, int trial) const {
  return deriveSeed(deriveSeed(cfg_.seed, kMeanTag, static_cast<std::uint64_t>(run)),
                    static_cast<std::uint64_t>(generation), static_cast<std::uint64_t>(trial));
}

std::uint64_t EvolutionStudy::reevaluationSeed(int run, int trial) const {
  return deriveSeed(deriveSeed(cfg_.seed, kReevTag), static_cast<std::uint64_t>(run), static_cast<std::uint64_t>(trial));
}

std::uint64_t EvolutionStudy::postEvaluationSeed(int run, int trial) const {
  return deriveSeed(deriveSeed(cfg_.seed, kPostTag), static_cast<std::uint64_t>(run), static_cast<std::uint64_t>(trial));
}

std::uint64_t EvolutionStudy::optimiserSeed(int run) const {
  return deriveSeed(cfg_.seed, kCmaesTag, static_cast<std::uint64_t>(run));
}

Cmaes EvolutionStudy::startRun(int run, const std::optional<CmaesState>& resume) const {
  CmaesOptions options;
  options.max_generations = cfg_.generations;
  if (resume) return Cmaes(*resume, cfg_.population, options);
  return Cmaes(Eigen::VectorXd::Zero(8), cfg_.sigma0, cfg_.population, optimiserSeed(run), options);
}

TrialSetup EvolutionStudy::evaluationTrial(int run, int generation, int candidate, int trial, const Controller& c) const {
  return trialFor(cfg_, c, cfg_.duration_s, evaluationSeed(run, generation, candidate, trial));
}

TrialSetup EvolutionStudy::meanTrial(int run, int generation, int trial, const Controller& c) const {
  return trialFor(cfg_, c, cfg_.duration_s, meanEvaluationSeed(run, generation, trial));
}

TrialSetup EvolutionStudy::reevaluationTrial(int run, int trial, const Controller& c) const {
  return trialFor(cfg_, c, cfg_.duration_s, reevaluationSeed(run, trial));
}

TrialSetup EvolutionStudy::postTrial(int run, int trial, const Controller& c) const {
  return trialFor(cfg_, c, cfg_.duration_s, postEvaluationSeed(run, trial));
}

std::vector<double> EvolutionStudy::candidateFitness(const std::vector<double>& trial_f) const {
  std::vector<double> f(cfg_.population);
  for (int c = 0; c < cfg_.population; ++c) {
    double sum = 0;
    for (int t = 0; t < cfg_.trials; ++t) sum += trial_f[static_cast<std::size_t>(c) * cfg_.trials + t];
    f[c] = sum / cfg_.trials;
  }
  return f;
}

GenerationReport EvolutionStudy::report(int run, const Cmaes& es, const std::vector<double>& f) {
  std::vector<double> sorted = f;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t n = sorted.size();
  GenerationReport g;
  g.run = run;
  g.generation = es.state().generation;
  g.best = sorted.front();
  g.median = median(sorted);
  double sum = 0;
  for (double x : f) sum += x;
  g.mean = sum / static_cast<double>(n);
  g.sigma = es.sigma();
  g.best_so_far_genotype = toGenotype(es.state().best_x);
  g.best_so_far = controllerFromGenotype(g.best_so_far_genotype);
  g.best_so_far_fitness = es.state().best_f;
  g.state = &es.state();
  return g;
}

RunChoice EvolutionStudy::reevaluationChoice(const std::vector<RatedCandidate>& top,
                                             const std::vector<std::pair<double, double>>& metrics) const {
  RunChoice choice;
  choice.method = Selection::kReevaluate;
  const int n = cfg_.reevaluate_trials;
  for (std::size_t k = 0; k < top.size(); ++k) {
    Reevaluated r{top[k], 0, 0};
    for (int t = 0; t < n; ++t) {
      r.mean_fitness += metrics[k * static_cast<std::size_t>(n) + static_cast<std::size_t>(t)].first;
      r.mean_success += metrics[k * static_cast<std::size_t>(n) + static_cast<std::size_t>(t)].second;
    }
    r.mean_fitness /= n;
    r.mean_success /= n;
    choice.reevaluated.push_back(r);
  }
  // top is best-rated first, so the strict < keeps the better first rating on a tie
  std::size_t best = 0;
  for (std::size_t k = 1; k < choice.reevaluated.size(); ++k)
    if (choice.reevaluated[k].mean_fitness < choice.reevaluated[best].mean_fitness) best = k;
  if (!choice.reevaluated.empty()) {
    choice.candidate = choice.reevaluated[best].candidate;
    choice.genotype = choice.candidate->genotype;
  }
  return choice;
}

RunOutcome EvolutionStudy::outcome(int run, const Cmaes& es, RunChoice choice, PostEvaluation post) {
  RunOutcome out;
  out.run = run;
  out.generations = es.state().generation;
  out.stop = es.stopReason();
  out.best_genotype = toGenotype(es.state().best_x);
  out.best = controllerFromGenotype(out.best_genotype);
  out.best_fitness = es.state().best_f;
  out.choice = std::move(choice);
  out.post = std::move(post);
  return out;
}

int EvolutionStudy::selectFinal(const std::vector<RunOutcome>& runs) {
  int best = -1;
  for (int i = 0; i < static_cast<int>(runs.size()); ++i) {
    // with no post-evaluation, fall back to the fitness seen during evolution
    const auto score = [&](const RunOutcome& r) { return r.post.trials > 0 ? r.post.stats.mean_fitness : r.best_fitness; };
    if (best < 0 || score(runs[i]) < score(runs[best])) best = i;
  }
  return best;
}

}  // namespace herdlab::jobs
