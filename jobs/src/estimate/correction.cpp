#include "herdlab/jobs/estimate/correction.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <mutex>

#include "herdlab/jobs/stats/stats.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

CostCorrection correctionFrom(const std::vector<double>& ratios) {
  std::vector<double> r;
  for (double x : ratios) {
    if (static_cast<int>(r.size()) == kCorrectionExperiments) break;
    if (x > 0 && std::isfinite(x)) r.push_back(x);
  }
  CostCorrection k;
  if (r.empty()) return k;
  k.factor = std::clamp(median(r), kCorrectionMin, kCorrectionMax);
  k.experiments = static_cast<int>(r.size());
  return k;
}

CostCorrection correctionFor(Storage& storage, const Calibration& c, int workers) {
  try {
    return correctionFrom(storage.costRatios(c.machine, c.binary, c.measured_at, workers, kCorrectionExperiments));
  } catch (const std::exception& e) {
    // the database cannot be read now: the calibration alone (said once per process)
    static std::once_flag said;
    std::call_once(said, [&] { std::cerr << "herdlab: estimates go without the correction from finished runs: " << e.what() << "\n"; });
    return {};
  }
}

CostModel correctedModelFor(Storage& storage, int workers) {
  const Calibration c = costModelFor(storage).calibration();
  return CostModel(c, correctionFor(storage, c, workers));
}

}  // namespace herdlab::jobs
