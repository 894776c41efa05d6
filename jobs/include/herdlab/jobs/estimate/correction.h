// The correction from the experiments this machine finished (cost_model.h).
#pragma once

#include "herdlab/jobs/estimate/calibration.h"

namespace herdlab::jobs {

// The correction from observed ratios (CPU time / model time, newest first); ratios that
// are not positive and finite are left out.
CostCorrection correctionFrom(const std::vector<double>& ratios);
// The correction the database's observations give for this calibration (of its machine and
// binary) on `workers` workers; none if the database cannot be read now.
CostCorrection correctionFor(Storage& storage, const Calibration& calibration, int workers);
// costModelFor's model with that correction: what estimates for `workers` workers use.
CostModel correctedModelFor(Storage& storage, int workers);

}  // namespace herdlab::jobs
