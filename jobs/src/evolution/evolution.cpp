#include "herdlab/jobs/evolution/evolution.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "herdlab/jobs/running/parallel.h"
#include "herdlab/jobs/spec/world_json.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"

namespace herdlab::jobs {
namespace {

constexpr std::uint64_t kPostTag = 0x706F7374ULL;   // "post"
constexpr std::uint64_t kCmaesTag = 0x636D6165ULL;  // "cmae"

Genotype toGenotype(const Eigen::VectorXd& x) { return genotypeOf(x); }

TrialSetup trialFor(const EvolutionConfig& c, const Controller& ctrl, double duration, std::uint64_t seed) {
  return {.shepherds = c.shepherds, .active = c.active, .passive = c.passive, .duration_s = duration,
          .controller = ctrl, .seed = seed};
}

void throwIfCancelled(const std::atomic<bool>* cancel) {
  if (cancel && cancel->load()) throw std::runtime_error("cancelled");
}

}  // namespace

Genotype genotypeOf(const Eigen::VectorXd& x) {
  Genotype z{};
  for (int i = 0; i < 8; ++i) z[i] = x[i];
  return z;
}

bool applyScenario(const std::string& scenario, int elements, int& active, int& passive) {
  if (scenario == "active") {
    active = elements;
    passive = 0;
  } else if (scenario == "passive") {
    active = 0;
    passive = elements;
  } else if (scenario == "combined") {
    passive = elements / 2;
    active = elements - passive;  // odd n: the extra one is active
  } else {
    return false;
  }
  return true;
}

Problems EvolutionConfig::validate() const {
  Problems p;
  auto atLeast = [&](const char* field, long v, long lo, long hi) {
    if (v < lo || v > hi)
      p.push_back({std::string("/params/") + field,
                   "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v)});
  };
  atLeast("generations", generations, 1, 100000);
  atLeast("population", population, 2, 10000);
  atLeast("trials", trials, 1, 100000);
  atLeast("runs", runs, 1, 10000);
  atLeast("post_evaluations", post_evaluations, 0, 1000000);
  if (!(sigma0 > 0 && sigma0 <= 100)) p.push_back({"/params/sigma0", "must be a number in (0, 100]"});
  validateWorld(world, "/world", p);
  TrialSetup s = trialFor(*this, Controller{}, duration_s, 0);
  for (const FieldError& e : s.validate(world)) p.push_back({"/params/" + e.field, e.problem});
  return p;
}

long EvolutionConfig::totalTrials() const {
  return static_cast<long>(runs) * (static_cast<long>(generations) * population * trials + post_evaluations);
}

double EvolutionConfig::simulatedSeconds() const {
  return static_cast<double>(runs) *
         (static_cast<double>(generations) * population * trials * duration_s + post_evaluations * duration_s);
}

EvolutionStudy::EvolutionStudy(EvolutionConfig config) : cfg_(std::move(config)) {
  if (Problems p = cfg_.validate(); !p.empty()) throw ValidationError(std::move(p));
}

std::uint64_t EvolutionStudy::evaluationSeed(int run, int generation, int candidate, int trial) const {
  return deriveSeed(deriveSeed(cfg_.seed, static_cast<std::uint64_t>(run), static_cast<std::uint64_t>(generation)),
                    static_cast<std::uint64_t>(candidate), static_cast<std::uint64_t>(trial));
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
  g.median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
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

RunOutcome EvolutionStudy::outcome(int run, const Cmaes& es, PostEvaluation post) {
  RunOutcome out;
  out.run = run;
  out.generations = es.state().generation;
  out.stop = es.stopReason();
  out.best_genotype = toGenotype(es.state().best_x);
  out.best = controllerFromGenotype(out.best_genotype);
  out.best_fitness = es.state().best_f;
  out.post = std::move(post);
  return out;
}

PostEvaluation EvolutionStudy::postEvaluate(int run, const Genotype& z, int threads, const TrialProgress& on_trial,
                                            const std::atomic<bool>* cancel) const {
  const Controller ctrl = controllerFromGenotype(z);
  const int n = cfg_.post_evaluations;
  std::vector<double> success(n), fitness(n);
  std::vector<std::optional<double>> completion(n);
  parallelFor(n, threads, [&](int t) {
    throwIfCancelled(cancel);
    const TrialResult r = runTrial(cfg_.world, postTrial(run, t, ctrl));
    success[t] = r.metrics.success;
    fitness[t] = r.metrics.fitness;
    completion[t] = r.metrics.completion_time;
    if (on_trial) on_trial();
  });
  throwIfCancelled(cancel);
  return PostEvaluation{n, cellStats(success, completion, fitness)};
}

RunOutcome EvolutionStudy::evolveRun(int run, int threads, const GenerationCallback& on_generation,
                                     const std::optional<CmaesState>& resume, const TrialProgress& on_trial,
                                     const std::atomic<bool>* cancel) const {
  Cmaes es = startRun(run, resume);
  const int lambda = cfg_.population, trials = cfg_.trials;
  std::vector<double> trial_f(static_cast<std::size_t>(lambda) * trials);

  while (!es.stopped()) {
    const int generation = es.state().generation;  // 0-based index of the one being evaluated
    const std::vector<Eigen::VectorXd>& candidates = es.ask();
    std::vector<Controller> controllers(lambda);
    for (int c = 0; c < lambda; ++c) controllers[c] = controllerFromGenotype(toGenotype(candidates[c]));

    // the generation's lambda x trials trials, spread over the threads
    parallelFor(lambda * trials, threads, [&](int task) {
      throwIfCancelled(cancel);
      const int c = task / trials, t = task % trials;
      trial_f[task] = runTrial(cfg_.world, evaluationTrial(run, generation, c, t, controllers[c])).metrics.fitness;
      if (on_trial) on_trial();
    });
    throwIfCancelled(cancel);
    const std::vector<double> f = candidateFitness(trial_f);
    es.tell(f);
    if (on_generation) on_generation(report(run, es, f));
  }
  const Genotype best = toGenotype(es.state().best_x);
  return outcome(run, es, postEvaluate(run, best, threads, on_trial, cancel));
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

EvolutionResult EvolutionStudy::run(int threads, const GenerationCallback& on_generation,
                                    const std::function<void(const RunOutcome&)>& on_run,
                                    const TrialProgress& on_trial) const {
  EvolutionResult result;
  for (int r = 0; r < cfg_.runs; ++r) {
    result.runs.push_back(evolveRun(r, threads, on_generation, std::nullopt, on_trial));
    if (on_run) on_run(result.runs.back());
  }
  result.best_run = selectFinal(result.runs);
  result.final_controller = result.runs[result.best_run].best;
  return result;
}

}  // namespace herdlab::jobs
