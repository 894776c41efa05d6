// The `world` object of a spec (SPEC 7) <-> herdlab::WorldConfig.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "herdlab/jobs/problems.h"
#include "herdlab/simcore/config.h"

namespace herdlab::jobs {

// Every world field with its resolved value, in SPEC 7's names.
nlohmann::json worldToJson(const WorldConfig& world);

// Applies the overrides in `j` (an object, possibly partial) to `world`. Wrong types and
// unknown fields are recorded at `pointer` + the field's path; ranges are not checked
// here (call validateWorld).
void applyWorldJson(const nlohmann::json& j, WorldConfig& world, const std::string& pointer,
                    Problems& problems);

// WorldConfig::validate() with its fields turned into pointers under `pointer`.
void validateWorld(const WorldConfig& world, const std::string& pointer, Problems& problems);

// Whether `path` ("sensor_half_angle", "init_region.side", ...) names a numeric world
// field; if so, sets it to `value` in `world`.
bool setWorldNumber(WorldConfig& world, const std::string& path, double value);

}  // namespace herdlab::jobs
