// Which stored experiment a spec is: `herdlab run SPEC.json` resumes that one (or writes
// its results) instead of starting again.
#pragma once

#include <optional>
#include <vector>

#include "herdlab/jobs/spec/spec.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::jobs {

// The newest stored experiment that `spec` is: the same resolved-spec hash, or one stored
// by an older herdlab whose resolved spec, read by this one, resolves to the same (a
// field added since then takes, by design, the value older experiments ran with).
std::optional<long> findExperiment(Storage& storage, const ExperimentSpec& spec, const ControllerLookup& lookup);

// Stored experiments submitted as exactly `submitted` that resolved to something else
// (under older defaults, e.g. the random walk's 1 cm/s): a new run of the same file is a
// new experiment, and they stay as they were.
std::vector<long> resolvedDifferently(Storage& storage, const nlohmann::json& submitted,
                                      const ExperimentSpec& spec, const ControllerLookup& lookup);

}  // namespace herdlab::jobs
