#include "herdlab/jobs/results/csv.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

namespace herdlab::jobs {

std::string csvNumber(double x) {
  if (!std::isfinite(x)) return "";
  return nlohmann::json(x).dump();
}

std::string csvStatistic(double x) {
  if (!std::isfinite(x)) return "";
  // a mean or a sum of fractions carries rounding noise in its last bits (0.94 read as
  // 0.9400000000000001): the 15-digit decimal when it is within 4 units in the last place
  char text[32];
  std::snprintf(text, sizeof text, "%.15g", x);
  const double near = std::strtod(text, nullptr);
  const double ulp = std::nextafter(std::fabs(x), HUGE_VAL) - std::fabs(x);
  return nlohmann::json(std::fabs(near - x) <= 4 * ulp ? near : x).dump();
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
std::string csvStatisticValue(const nlohmann::json& v) {
  return v.is_number_float() ? csvStatistic(v.get<double>()) : jsonFieldText(v);
}

}  // namespace herdlab::jobs
