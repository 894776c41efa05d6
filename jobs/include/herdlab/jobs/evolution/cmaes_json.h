// CmaesState <-> JSON, exactly: doubles are written in their shortest round-trip form
// and the RNG state as integers, so restoring gives the same run bit for bit.
#pragma once

#include <nlohmann/json.hpp>

#include "herdlab/simcore/cmaes.h"

namespace herdlab::jobs {

nlohmann::json cmaesStateToJson(const CmaesState& s);
// Throws std::invalid_argument if `j` is not a state of this shape.
CmaesState cmaesStateFromJson(const nlohmann::json& j);

}  // namespace herdlab::jobs
