#include "herdlab/jobs/spec/scenario.h"

namespace herdlab::jobs {

bool applyScenario(const std::string& scenario, int elements, int& active, int& passive) {
  if (scenario == "active") {
    active = elements;
    passive = 0;
  } else if (scenario == "passive") {
    active = 0;
    passive = elements;
  } else if (scenario == "combined") {
    passive = elements / 2;
    active = elements - passive;  // odd n: the extra one is active
  } else {
    return false;
  }
  return true;
}

}  // namespace herdlab::jobs
