#include "herdlab/jobs/spec/controllers.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include "herdlab/jobs/json_values.h"
#include "herdlab/jobs/spec/json_reader.h"

namespace herdlab::jobs {

using nlohmann::json;
namespace {

bool parseNumberList(const std::string& s, Controller& out) {
  std::stringstream ss(s);
  std::string item;
  std::size_t k = 0;
  while (std::getline(ss, item, ',')) {
    if (k >= 8) return false;
    try {
      std::size_t used = 0;
      out[k] = std::stod(item, &used);
      while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
      if (used != item.size()) return false;
    } catch (...) {
      return false;
    }
    ++k;
  }
  return k == 8;
}

}  // namespace

std::optional<ControllerRef> resolveController(const json& j, const std::string& pointer, Problems& problems,
                                               const ControllerLookup& lookup) {
  ControllerRef ref;
  if (j.is_object()) {
    // the resolved form {"name": ..., "values": [...]}: the values are authoritative
    Problems local;
    {
      ObjectReader r(j, pointer, local);
      const json* values = r.field("values");
      const json* name = r.field("name");
      if (!values) local.push_back({pointer + "/values", "is required"});
      else if (auto inner = resolveController(*values, pointer + "/values", local, lookup)) ref.values = inner->values;
      if (name && !name->is_null()) {
        if (name->is_string()) ref.name = name->get<std::string>();
        else local.push_back({pointer + "/name", "must be a string or null"});
      }
      r.finish();
    }
    if (!local.empty()) {
      problems.insert(problems.end(), local.begin(), local.end());
      return std::nullopt;
    }
    return ref;
  }
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (auto p = findPreset(s)) {
      ref.name = s;
      ref.values = *p;
    } else if (std::optional<Controller> stored = lookup ? lookup(s) : std::nullopt) {
      ref.name = s;
      ref.values = *stored;
    } else if (s.find(',') != std::string::npos) {
      if (!parseNumberList(s, ref.values)) {
        problems.push_back({pointer, "must be 8 comma-separated numbers, got \"" + s + "\""});
        return std::nullopt;
      }
    } else {
      problems.push_back({pointer, "unknown controller \"" + s + "\" (presets: A, P, A+P; or a stored name, or 8 numbers)"});
      return std::nullopt;
    }
  } else if (j.is_array()) {
    if (j.size() != 8) {
      problems.push_back({pointer, "must have exactly 8 values (vl0, vr0, ..., vl3, vr3), got " +
                                       std::to_string(j.size())});
      return std::nullopt;
    }
    for (std::size_t k = 0; k < 8; ++k) {
      if (!j[k].is_number()) {
        problems.push_back({pointer + "/" + std::to_string(k), "must be a number, got " + jsonTypeName(j[k])});
        return std::nullopt;
      }
      ref.values[k] = j[k].get<double>();
    }
  } else {
    problems.push_back({pointer, "must be a controller name, an array of 8 numbers or {\"name\", \"values\"}, got " + jsonTypeName(j)});
    return std::nullopt;
  }
  for (std::size_t k = 0; k < 8; ++k)
    if (!(ref.values[k] >= -1.0 && ref.values[k] <= 1.0)) {
      const double v = ref.values[k];  // "1,...,nan" parses: say nan, not JSON's null
      const std::string got = std::isfinite(v) ? json(v).dump() : std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
      problems.push_back({pointer + "/" + std::to_string(k), "must lie in [-1, 1], got " + got});
      return std::nullopt;
    }
  return ref;
}

std::string controllerNameProblem(const std::string& name) {
  const bool chars = !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_' || ch == '+' || ch == '.';
  });
  if (!chars) return "must be 1-64 characters of letters, digits, '-', '_', '+', '.'";
  if (name.find_first_not_of('.') == std::string::npos) return "must not be only dots ('.' and '..' name no path)";
  return {};
}

json controllerToJson(const ControllerRef& c) {
  json j = {{"values", c.values}};
  j["name"] = orNull(c.name);
  return j;
}

}  // namespace herdlab::jobs
