// What an experiment will cost on this machine's workers (cost_model.h).
#pragma once

#include "herdlab/jobs/estimate/cost_model.h"

namespace herdlab::jobs {

struct ExperimentSpec;
struct Estimate;

// An evolution's candidates herd more as CMA-ES learns, and the learning is counted in
// generations, faster the more trials rate each candidate: with 20 trials per rating the
// candidates cost as much as A+P's trials by generation 17 (a 40-generation run with the
// published settings, docs/reproduction.md); with 3 trials per rating, 24 runs (20 or 40
// generations, λ 10 and 20, three scenarios) cost on average 0.29 of the way from
// first-generation candidates to A+P over their generations 1-20 with both kinds of
// elements, 0.21 with passive ones only and 0.15 with active ones only. So generation g's trials are costed as a share min(1, (g - 1/2) / G)
// of A+P's and the rest as a first generation's, with G = 17 (20 / trials)^0.4
// generations (36 for 3 trials; fitted at 3 and 20 only), times a scenario factor linear
// in the active share: 1.4 with passive elements only, 1 at half, 2 with active ones only.
// Between runs of one spec the share varies a lot (its standard deviation over 20
// generations is about 0.15, so one quick run's time can differ from the estimate by about
// a fifth either way): this is the mean over runs.
double herdingGenerations(int trials_per_rating, double active_share);

// Expected wall time of the experiment on `workers` workers of this machine.
Estimate estimate(const ExperimentSpec& spec, int workers, const CostModel& model);

}  // namespace herdlab::jobs
