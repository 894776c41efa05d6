#include "herdlab/simcore/controller.h"

#include <cmath>

namespace herdlab {

const std::vector<NamedController>& presetControllers() {
  static const std::vector<NamedController> presets = {
      {"A", {0.459, 0.983, 0.995, 0.161, 0.738, -0.958, -0.163, 0.948},
       "published, evolved with active elements only"},
      {"P", {0.997, 0.632, 0.925, 1.000, -0.996, -1.000, 0.995, 0.703},
       "published, evolved with passive elements only"},
      {"A+P", {0.592, 0.939, 1.000, 0.917, 0.729, -0.998, 0.794, 0.983},
       "published, evolved with a 5 + 5 mixture"},
  };
  return presets;
}

std::optional<Controller> findPreset(std::string_view name) {
  for (const auto& p : presetControllers())
    if (p.name == name) return p.values;
  return std::nullopt;
}

Controller controllerFromGenotype(const std::array<double, 8>& z) {
  Controller v{};
  // tanh(z/2) is the same function as (1 - e^-z)/(1 + e^-z) and does not overflow
  for (std::size_t k = 0; k < 8; ++k) v[k] = std::tanh(0.5 * z[k]);
  return v;
}

bool controllerInRange(const Controller& c) {
  for (double v : c)
    if (!(v >= -1.0 && v <= 1.0)) return false;
  return true;
}

}  // namespace herdlab
