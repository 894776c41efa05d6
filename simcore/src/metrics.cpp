#include "herdlab/simcore/metrics.h"

#include <cmath>

namespace herdlab {

SecondSample fitnessTerm(std::span<const Vec2d> elements, Vec2d goal, double radius_cm) {
  SecondSample s;
  const double n = static_cast<double>(elements.size());
  if (elements.empty()) return s;
  // centroid of all elements
  double cx = 0, cy = 0;
  for (const Vec2d& p : elements) {
    cx += p.x;
    cy += p.y;
  }
  cx /= n;
  cy /= n;
  // scatter around the centroid, normalised by 4 n r^2
  double scatter = 0;
  for (const Vec2d& p : elements) scatter += (cx - p.x) * (cx - p.x) + (cy - p.y) * (cy - p.y);
  s.dispersion = scatter / (4.0 * n * radius_cm * radius_cm);
  // squared distance of the centroid to the goal
  const double d2 = (cx - goal.x) * (cx - goal.x) + (cy - goal.y) * (cy - goal.y);
  s.centroid_distance_cm = std::sqrt(d2);
  s.f = s.dispersion * d2;
  return s;
}

double fractionInside(std::span<const Vec2d> elements, Vec2d goal, double region_radius_cm) {
  if (elements.empty()) return 0;
  const double r2 = region_radius_cm * region_radius_cm;
  int inside = 0;
  for (const Vec2d& p : elements)
    if ((p.x - goal.x) * (p.x - goal.x) + (p.y - goal.y) * (p.y - goal.y) <= r2) ++inside;
  return static_cast<double>(inside) / static_cast<double>(elements.size());
}

MetricsRecorder::MetricsRecorder(const WorldConfig& world, double duration_s)
    : goal_{world.goal.x_cm, world.goal.y_cm},
      radius_cm_(world.body.radius_cm),
      region_radius_cm_(world.goal_region_radius_cm),
      last_second_(static_cast<int>(std::floor(duration_s + 1e-9))) {
  m_.series.reserve(static_cast<std::size_t>(std::max(0, last_second_)));
}

void MetricsRecorder::observe(double t_s, std::span<const Vec2d> elements) {
  const bool need_fraction = !m_.completion_time || next_second_ <= last_second_;
  if (!need_fraction) return;
  const double inside = fractionInside(elements, goal_, region_radius_cm_);
  if (!m_.completion_time && inside >= 1.0) m_.completion_time = t_s;
  // one sample per whole simulated second
  if (next_second_ <= last_second_ && t_s >= next_second_ - 1e-9) {
    SecondSample s = fitnessTerm(elements, goal_, radius_cm_);
    s.t_s = next_second_;
    s.fraction_inside = inside;
    m_.fitness += s.t_s * s.f;
    m_.series.push_back(s);
    ++next_second_;
  }
}

TrialMetrics MetricsRecorder::finish(std::span<const Vec2d> elements) && {
  m_.success = fractionInside(elements, goal_, region_radius_cm_);
  return std::move(m_);
}

}  // namespace herdlab
