// Controllers as a spec, a request or the dashboard names them: a preset (A, P, A+P), a
// stored name, 8 numbers, or the resolved form {"name", "values"} (docs/model.md §4).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "herdlab/jobs/spec/problems.h"
#include "herdlab/simcore/controller.h"

namespace herdlab::jobs {

// Looks up a stored controller by name (presets are always known); nullopt if unknown.
using ControllerLookup = std::function<std::optional<Controller>(const std::string&)>;

struct ControllerRef {
  std::string name;  // empty for an inline vector
  Controller values{};
};

// A controller given by name (preset or `lookup`), as an array of 8 numbers, or as a
// string of 8 comma-separated numbers. Problems are recorded at `pointer`.
// A stored controller's name, as POST /controllers and an evolution's controller_name
// take it: 1-64 letters, digits, '-', '_', '+', '.', and not only dots (GET
// /controllers/{name} could not reach "." or ".."). The problem, or empty if it is fine.
std::string controllerNameProblem(const std::string& name);

std::optional<ControllerRef> resolveController(const nlohmann::json& j, const std::string& pointer,
                                               Problems& problems, const ControllerLookup& lookup = {});
// The resolved form: {"name": name or null, "values": [8 numbers]}.
nlohmann::json controllerToJson(const ControllerRef& c);

}  // namespace herdlab::jobs
