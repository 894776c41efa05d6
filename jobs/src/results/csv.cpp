#include "herdlab/jobs/results/csv.h"

#include <cmath>
#include <nlohmann/json.hpp>

namespace herdlab::jobs {

std::string csvNumber(double x) {
  if (!std::isfinite(x)) return "";
  return nlohmann::json(x).dump();
}

std::string csvText(const std::string& s) {
  const bool formula = !s.empty() && std::string("=+-@\t\r").find(s[0]) != std::string::npos &&
                       s.find_first_not_of("0123456789.eE+-; ") != std::string::npos;
  const std::string text = formula ? "'" + s : s;
  if (!formula && text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

namespace {
template <class Json>
std::string jsonFieldText(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return csvText(v.template get<std::string>());
  return v.dump();
}
}  // namespace

std::string csvValue(const nlohmann::json& v) { return jsonFieldText(v); }
std::string csvValue(const nlohmann::ordered_json& v) { return jsonFieldText(v); }

}  // namespace herdlab::jobs
