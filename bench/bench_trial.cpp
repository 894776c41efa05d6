// Simulation throughput (issue 2): simulated seconds per wall-clock second on one thread
// for a small and a crowded setup, and trials per second on one and two threads.
//   build/bench/bench_trial --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include "herdlab/jobs/parallel.h"
#include "herdlab/simcore/rng.h"
#include "herdlab/simcore/trial.h"

namespace {

using namespace herdlab;

TrialSetup setupFor(int m, int na, int np, double duration, std::uint64_t seed) {
  return {.shepherds = m, .active = na, .passive = np, .duration_s = duration, .controller = *findPreset("A+P"), .seed = seed};
}

void simSeconds(benchmark::State& state, int m, int na, int np, double duration) {
  const WorldConfig world;
  std::uint64_t trial = 0;
  double simulated = 0;
  for (auto _ : state) {
    TrialResult r = runTrial(world, setupFor(m, na, np, duration, trialSeed(1, 0, trial++)));
    benchmark::DoNotOptimize(r.metrics.fitness);
    simulated += duration;
  }
  state.counters["sim_s_per_s"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}

void BM_Trial_m3_na5_np5(benchmark::State& s) { simSeconds(s, 3, 5, 5, 200); }
void BM_Trial_m25_na50_np50(benchmark::State& s) { simSeconds(s, 25, 50, 50, 20); }
BENCHMARK(BM_Trial_m3_na5_np5)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Trial_m25_na50_np50)->Unit(benchmark::kMillisecond)->UseRealTime();

// trials per second of the default evolution trial shape (m=3, 5+5), 8 trials per batch
void BM_TrialsPerSecond(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const WorldConfig world;
  const int batch = 8;
  std::uint64_t base = 0;
  for (auto _ : state) {
    jobs::parallelFor(batch, threads, [&](int i) {
      TrialResult r = runTrial(world, setupFor(3, 5, 5, 100, trialSeed(2, 0, base + i)));
      benchmark::DoNotOptimize(r.metrics.fitness);
    });
    base += batch;
  }
  state.counters["trials_per_s"] =
      benchmark::Counter(static_cast<double>(batch) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrialsPerSecond)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
