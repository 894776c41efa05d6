// docs/model.md §4: the outcomes of a trial, computed from element positions.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "herdlab/simcore/config.h"

namespace herdlab {

// One sample of the per-second time series.
struct SecondSample {
  int t_s = 0;                      // simulated second, 1 ... duration
  double fraction_inside = 0;       // fraction of elements inside the goal region
  double centroid_distance_cm = 0;  // |x_bar - g|
  double dispersion = 0;            // 1/(4 n r^2) * sum_j |x_bar - x_j|^2
  double f = 0;                     // f(t) = dispersion * |x_bar - g|^2
};

// f(t) of docs/model.md §4 and its parts, for one set of element positions.
SecondSample fitnessTerm(std::span<const Vec2d> elements, Vec2d goal, double radius_cm);

// Fraction of elements whose centre lies in the goal region (distance <= region radius).
double fractionInside(std::span<const Vec2d> elements, Vec2d goal, double region_radius_cm);

struct TrialMetrics {
  double success = 0;                     // fraction inside at the end
  std::optional<double> completion_time;  // first control-step time with all inside
  double fitness = 0;                     // F = sum_t t * f(t), lower is better
  std::vector<SecondSample> series;       // one per simulated second
};

// Fed the element positions at every control-step time t = 0, dt, ..., duration in order;
// samples f at each whole second and watches for completion.
class MetricsRecorder {
 public:
  MetricsRecorder(const WorldConfig& world, double duration_s);
  void observe(double t_s, std::span<const Vec2d> elements);
  // The outcomes; `elements` are the positions at the end of the trial.
  TrialMetrics finish(std::span<const Vec2d> elements) &&;

 private:
  Vec2d goal_;
  double radius_cm_;
  double region_radius_cm_;
  int last_second_;
  int next_second_ = 1;
  TrialMetrics m_;
};

}  // namespace herdlab
