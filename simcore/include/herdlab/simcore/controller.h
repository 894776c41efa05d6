// docs/model.md §2: the reactive controller, and docs/model.md §5: the published reference controllers.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace herdlab {

// v = (vl0, vr0, vl1, vr1, vl2, vr2, vl3, vr3) in [-1, 1]^8; reading I drives (vl_I, vr_I).
using Controller = std::array<double, 8>;

struct NamedController {
  std::string name;
  Controller values;
  std::string description;
};

// The presets A, P and A+P of docs/model.md §5, in that order.
const std::vector<NamedController>& presetControllers();
std::optional<Controller> findPreset(std::string_view name);

// docs/model.md §6: genotype z in R^8 -> controller, v_k = (1 - e^-z_k) / (1 + e^-z_k) = tanh(z_k / 2).
Controller controllerFromGenotype(const std::array<double, 8>& z);

// Whether every value lies in [-1, 1] (and is finite).
bool controllerInRange(const Controller& c);

}  // namespace herdlab
