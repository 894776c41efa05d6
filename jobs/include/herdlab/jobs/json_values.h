// Values that may be missing, as JSON: null where there is none.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace herdlab::jobs {

inline nlohmann::json orNull(const std::optional<double>& x) { return x ? nlohmann::json(*x) : nlohmann::json(nullptr); }
// an empty text is none
inline nlohmann::json orNull(const std::string& s) { return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s); }

}  // namespace herdlab::jobs
