// libFuzzer: arbitrary bytes as an experiment spec, a trial request and a CMA-ES state.
// Parsing may reject anything; it must never crash, hang or leak.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>

#include "herdlab/jobs/evolution/cmaes_json.h"
#include "herdlab/jobs/running/simulate.h"
#include "herdlab/jobs/spec/spec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  try {
    const herdlab::jobs::ExperimentSpec spec = herdlab::jobs::parseSpec(j);
    (void)herdlab::jobs::parseSpec(spec.resolved);  // the resolved form parses too
  } catch (const herdlab::jobs::ValidationError&) {
  }
  try {
    (void)herdlab::jobs::parseSimulateRequest(j);
  } catch (const herdlab::jobs::ValidationError&) {
  }
  try {
    (void)herdlab::jobs::cmaesStateFromJson(j);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
