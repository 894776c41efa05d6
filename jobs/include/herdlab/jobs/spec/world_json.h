// The `world` object of a spec (docs/model.md §7) <-> herdlab::WorldConfig.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/simcore/config.h"

namespace herdlab::jobs {

// Every world field with its resolved value, in the names of docs/model.md §7.
nlohmann::json worldToJson(const WorldConfig& world);

// Applies the overrides in `j` (an object, possibly partial) to `world`. Wrong types and
// unknown fields are recorded at `pointer` + the field's path; ranges are not checked
// here (call validateWorld).
void applyWorldJson(const nlohmann::json& j, WorldConfig& world, const std::string& pointer,
                    Problems& problems);

// WorldConfig::validate() with its fields turned into pointers under `pointer`.
void validateWorld(const WorldConfig& world, const std::string& pointer, Problems& problems);

// A world field found by its dotted path: a number, or one of `choices` (e.g.
// init_region.shape: "square", "disk").
struct WorldField {
  std::vector<std::string> choices;  // empty for a numeric field
  bool numeric() const { return choices.empty(); }
};
std::optional<WorldField> worldField(const std::string& path);

// Sets the world field at `path` ("sensor_half_angle", "init_region.side",
// "active.order", ...) to `value` (a number, or one of the field's choices). False if
// there is no such field or the value is not one it takes.
bool setWorldValue(WorldConfig& world, const std::string& path, const nlohmann::json& value);
// setWorldValue for numeric fields.
bool setWorldNumber(WorldConfig& world, const std::string& path, double value);

}  // namespace herdlab::jobs
