#include "herdlab/simcore/sensors.h"

#include <cmath>
#include <limits>

#include "herdlab/simcore/rng.h"

namespace herdlab {

const char* bodyKindName(BodyKind k) {
  switch (k) {
    case BodyKind::kShepherd: return "shepherd";
    case BodyKind::kActive: return "active";
    case BodyKind::kPassive: return "passive";
    case BodyKind::kGoal: return "goal";
  }
  return "?";
}

SensorGeometry::SensorGeometry(double half_angle_deg)
    : ray_(half_angle_deg <= 0.0),
      cos_a_(std::cos(half_angle_deg * M_PI / 180.0)),
      sin_a_(std::sin(half_angle_deg * M_PI / 180.0)) {}

Reading SensorGeometry::sense(double x, double y, double hx, double hy,
                              std::span<const Disk> bodies, int self) const {
  Reading r;
  double nearest = std::numeric_limits<double>::infinity();
  BodyKind nearest_kind = BodyKind::kShepherd;
  const int n = static_cast<int>(bodies.size());
  for (int j = 0; j < n; ++j) {
    if (j == self) continue;
    const Disk& b = bodies[j];
    const double rx = b.x - x, ry = b.y - y;
    const double along = rx * hx + ry * hy;
    const double cross = hx * ry - hy * rx;  // > 0: the body's centre is to the left
    const double perp = std::abs(cross);
    const double rad = b.radius;
    double dist;
    if (ray_) {
      // ideal ray: seen if the ray meets the disk; distance = where it enters
      if (along <= 0 || perp > rad) continue;
      dist = along - std::sqrt(rad * rad - perp * perp);
    } else {
      // a cone of half-angle a: seen if the centre lies inside it, or the disk reaches the
      // nearer boundary ray; distance = centre distance - radius. Most bodies are far
      // from the cone: farther from the nearer boundary's line than the radius (the ray is
      // part of that line, so the disk cannot reach it), they are rejected at once
      if (perp * cos_a_ - along * sin_a_ > rad) continue;
      const bool centre_inside = along > 0 && perp * cos_a_ <= along * sin_a_;
      if (!centre_inside) {
        const double s = cross >= 0 ? 1.0 : -1.0;
        const double bx = hx * cos_a_ - s * hy * sin_a_;
        const double by = hy * cos_a_ + s * hx * sin_a_;
        const double along_b = rx * bx + ry * by;
        const double d2 = along_b > 0 ? (bx * ry - by * rx) * (bx * ry - by * rx)
                                      : rx * rx + ry * ry;
        if (d2 > rad * rad) continue;
      }
      dist = std::sqrt(rx * rx + ry * ry) - rad;
    }
    // the goal is taller than everything: nothing occludes it
    if (b.kind == BodyKind::kGoal) r.goal = true;
    if (dist < nearest) {
      nearest = dist;
      nearest_kind = b.kind;
    }
  }
  // the element bit: the nearest seen body is an element
  r.element = nearest < std::numeric_limits<double>::infinity() && isElement(nearest_kind);
  return r;
}

Reading applySensorNoise(Reading truth, const SensorNoiseConfig& noise, Rng& rng) {
  const double ug = rng.uniform();
  const double ue = rng.uniform();
  Reading out = truth;
  out.goal = truth.goal ? !(ug < noise.goal_fn) : (ug < noise.goal_fp);
  out.element = truth.element ? !(ue < noise.element_fn) : (ue < noise.element_fp);
  return out;
}

}  // namespace herdlab
