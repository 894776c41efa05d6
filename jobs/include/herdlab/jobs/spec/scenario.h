// Scenarios (docs/model.md §6): how n elements split into active and passive ones. Every
// kind that takes "scenario" or "scenarios" uses this.
#pragma once

#include <string>

namespace herdlab::jobs {

// Sets counts from a scenario name with n elements: active (n_a = n), passive (n_p = n),
// combined (n_a = n_p = n/2, the odd one active). False for an unknown name.
bool applyScenario(const std::string& scenario, int elements, int& active, int& passive);

}  // namespace herdlab::jobs
