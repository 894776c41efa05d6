// Evolution cost (issue 3): the wall time of one default generation (lambda = 20,
// 20 trials x 600 s, combined scenario) on two threads, and the optimiser's own time per
// generation (one ask + tell), whose ratio is the optimiser's share.
//   build/bench/bench_evolution
#include <benchmark/benchmark.h>

#include "herdlab/jobs/evolution/evolution.h"
#include "herdlab/simcore/cmaes.h"

namespace {

using namespace herdlab;

void BM_DefaultGeneration(benchmark::State& state) {
  jobs::EvolutionConfig c;  // docs/model.md §6 defaults
  c.generations = 1;
  c.runs = 1;
  c.post_evaluations = 0;
  const int threads = static_cast<int>(state.range(0));
  int run = 0;
  for (auto _ : state) {
    const jobs::EvolutionStudy study(c);
    benchmark::DoNotOptimize(study.evolveRun(run++, threads));
  }
  state.counters["trials"] = c.population * c.trials;
}
BENCHMARK(BM_DefaultGeneration)->Arg(2)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();

void BM_CmaesAskTell(benchmark::State& state) {
  Cmaes es(Eigen::VectorXd::Zero(8), 0.72, 20, 1);
  std::vector<double> f(20);
  for (auto _ : state) {
    const auto& x = es.ask();
    for (int k = 0; k < 20; ++k) f[k] = x[k].squaredNorm();  // negligible stand-in for evaluation
    es.tell(f);
    if (es.stopped()) es = Cmaes(Eigen::VectorXd::Zero(8), 0.72, 20, 1);
  }
}
BENCHMARK(BM_CmaesAskTell)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
