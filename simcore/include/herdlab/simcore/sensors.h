// docs/model.md §2: the two line-of-sight sensors of a shepherd (goal bit, element bit).
#pragma once

#include <cstdint>
#include <span>

#include "herdlab/simcore/config.h"

namespace herdlab {

class Rng;

enum class BodyKind : std::uint8_t { kShepherd = 0, kActive = 1, kPassive = 2, kGoal = 3 };
inline bool isElement(BodyKind k) { return k == BodyKind::kActive || k == BodyKind::kPassive; }
const char* bodyKindName(BodyKind k);

// A body as the sensors see it: a disk.
struct Disk {
  double x = 0, y = 0, radius = 0;
  BodyKind kind = BodyKind::kShepherd;
};

struct Reading {
  bool goal = false;     // g
  bool element = false;  // e
  // I = e + 2 g (docs/model.md §2)
  int value() const { return (element ? 1 : 0) + (goal ? 2 : 0); }
};

// The sensors' cone, computed once from sensor_half_angle.
class SensorGeometry {
 public:
  explicit SensorGeometry(double half_angle_deg);
  // The true reading of a sensor at (x, y) looking along the unit vector (hx, hy), among
  // `bodies` (the goal object included); body `self` is skipped.
  Reading sense(double x, double y, double hx, double hy, std::span<const Disk> bodies,
                int self) const;

 private:
  bool ray_;            // half angle 0: an ideal ray
  double cos_a_, sin_a_;
};

// docs/model.md §2 noise: each bit flips independently, true 0 -> 1 with p_fp, true 1 -> 0 with p_fn.
// Draws exactly two uniforms from `rng` (goal bit first), whatever the reading.
Reading applySensorNoise(Reading truth, const SensorNoiseConfig& noise, Rng& rng);

}  // namespace herdlab
