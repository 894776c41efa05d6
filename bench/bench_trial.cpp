// Simulation throughput: simulated seconds per wall-clock second on one thread for the
// trial shapes that studies run (an evolution's m = 3 trials of 600 s, with 5 + 5 and
// 0 + 10 elements; a crowded generalization cell of 125 bodies for 300 s), and trials
// per second of the evolution's shape on one and two threads. Short trials are not the
// same workload: bodies start spread out and crowd later, so a 20 s trial of 125 bodies
// ran at twice the speed of a 300 s one.
//   build/bench/bench_trial
#include <benchmark/benchmark.h>

#include "herdlab/jobs/running/parallel.h"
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

void BM_Trial_m3_na5_np5_600s(benchmark::State& s) { simSeconds(s, 3, 5, 5, 600); }
void BM_Trial_m3_na0_np10_600s(benchmark::State& s) { simSeconds(s, 3, 0, 10, 600); }
void BM_Trial_m25_na50_np50_300s(benchmark::State& s) { simSeconds(s, 25, 50, 50, 300); }
BENCHMARK(BM_Trial_m3_na5_np5_600s)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_Trial_m3_na0_np10_600s)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_Trial_m25_na50_np50_300s)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(5.0);

// trials per second of the default evolution trial shape (m=3, 5+5, 600 s), 8 per batch
void BM_TrialsPerSecond(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const WorldConfig world;
  const int batch = 8;
  std::uint64_t base = 0;
  for (auto _ : state) {
    jobs::parallelFor(batch, threads, [&](int i) {
      TrialResult r = runTrial(world, setupFor(3, 5, 5, 600, trialSeed(2, 0, base + i)));
      benchmark::DoNotOptimize(r.metrics.fitness);
    });
    base += batch;
  }
  state.counters["trials_per_s"] =
      benchmark::Counter(static_cast<double>(batch) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrialsPerSecond)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
