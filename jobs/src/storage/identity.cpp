#include "herdlab/jobs/storage/identity.h"

namespace herdlab::jobs {
namespace {

// The resolved spec that this build reads out of a stored one (nullopt if it no longer
// parses, e.g. a controller name that is gone).
std::optional<nlohmann::json> reresolved(const ExperimentRow& row, const ControllerLookup& lookup) {
  try {
    return parseSpec(row.resolved, lookup).resolved;
  } catch (const ValidationError&) {
    return std::nullopt;
  }
}

}  // namespace

std::optional<long> findExperiment(Storage& storage, const ExperimentSpec& spec, const ControllerLookup& lookup) {
  if (std::optional<long> id = storage.findByHash(specHash(spec.resolved))) return id;
  for (const ExperimentRow& row : storage.experimentsNamed(kindName(spec.kind), spec.name))
    if (reresolved(row, lookup) == spec.resolved) return row.id;
  return std::nullopt;
}

std::vector<long> resolvedDifferently(Storage& storage, const nlohmann::json& submitted,
                                      const ExperimentSpec& spec, const ControllerLookup& lookup) {
  std::vector<long> out;
  for (const ExperimentRow& row : storage.experimentsNamed(kindName(spec.kind), spec.name))
    if (row.spec == submitted && reresolved(row, lookup) != spec.resolved) out.push_back(row.id);
  return out;
}

}  // namespace herdlab::jobs
