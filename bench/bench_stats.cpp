// The median's interval of one side of a comparison (GET /compare), by trials a side: the
// percentile bootstrap (2,000 resamples) and the order statistics the results take beyond
// 2,000 trials (jobs/stats/compare_stats.h medianInterval).
//   build/bench/bench_stats
#include <benchmark/benchmark.h>

#include <random>

#include "herdlab/jobs/stats/compare_stats.h"

namespace {

using namespace herdlab::jobs;

// completion times as a study gives them: log-normal, a fifth never completed
std::vector<std::optional<double>> times(std::size_t n) {
  std::mt19937_64 rng(1);
  std::lognormal_distribution<double> t(6.0, 0.5);
  std::vector<std::optional<double>> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(i % 5 == 0 ? std::nullopt : std::optional<double>(t(rng)));
  return out;
}

void BM_BootstrapMedian(benchmark::State& state) {
  const auto t = times(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(bootstrapMedian(t));
}
BENCHMARK(BM_BootstrapMedian)->Arg(5000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_OrderStatisticMedian(benchmark::State& state) {
  const auto t = times(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(orderStatisticMedian(t));
}
BENCHMARK(BM_OrderStatisticMedian)->Arg(5000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
