#include "herdlab/jobs/estimate/cost_model.h"

#include "axis.h"
#include "herdlab/jobs/estimate/reference.h"

namespace herdlab::jobs {

double CostModel::factor(int bodies) const {
  const Calibration& c = calibration_;
  if (c.factors.empty()) return 1.0;
  if (bodies <= c.bodies.front()) return c.factors.front();
  if (bodies >= c.bodies.back()) return c.factors.back();
  const auto [i, w] = estimate_detail::segment(c.bodies, bodies);
  return c.factors[i] + w * (c.factors[i + 1] - c.factors[i]);
}

double CostModel::trialSeconds(const TrialShape& shape) const {
  return referenceSeconds(shape) * factor(shape.shepherds + shape.active + shape.passive) * correction_.factor;
}

}  // namespace herdlab::jobs
