// Evolution cost: the wall time of one default generation (lambda = 20,
// 20 trials x 600 s, combined scenario) on two threads, and the optimiser's own time per
// generation (one ask + tell), whose ratio is the optimiser's share.
//   build/bench/bench_evolution
#include <benchmark/benchmark.h>

#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/storage/storage.h"
#include "herdlab/simcore/cmaes.h"

namespace {

using namespace herdlab;

// One generation through the evolution engine (the pool's, on a database in memory), as
// herdlab evolve and run run it; a new seed each iteration.
void BM_DefaultGeneration(benchmark::State& state) {
  jobs::Storage storage(":memory:");
  jobs::PoolOptions options;
  options.workers = static_cast<int>(state.range(0));
  jobs::Pool pool(storage, options);
  pool.costModel();  // this machine's calibration, measured once, outside the timing
  int seed = 0;
  for (auto _ : state) {
    const nlohmann::json spec = {{"kind", "evolution"}, {"name", "bench"}, {"seed", ++seed},
                                 {"params", {{"generations", 1}, {"runs", 1}, {"post_evaluations", 0}}}};
    benchmark::DoNotOptimize(pool.wait(pool.submit(spec)));
  }
  state.counters["trials"] = 20 * 20;  // docs/model.md §6 defaults: lambda x trials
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
