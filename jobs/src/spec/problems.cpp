#include "herdlab/jobs/spec/problems.h"

namespace herdlab::jobs {
namespace {
std::string summary(const Problems& ps) {
  std::string s = ps.empty() ? "invalid" : ps.front().pointer + ": " + ps.front().problem;
  if (ps.size() > 1) s += " (and " + std::to_string(ps.size() - 1) + " more)";
  return s;
}
}  // namespace

ValidationError::ValidationError(Problems problems)
    : std::runtime_error(summary(problems)), problems_(std::move(problems)) {}

std::string pointerFromDotted(const std::string& prefix, const std::string& dotted) {
  std::string p = prefix + "/";
  for (char c : dotted) p += c == '.' ? '/' : c;
  return p;
}

std::string thousands(double v) {
  const std::string digits = std::to_string(static_cast<long long>(v));
  const std::size_t sign = digits[0] == '-' ? 1 : 0;
  std::string out = digits.substr(0, sign);
  for (std::size_t i = sign; i < digits.size(); ++i) {
    if (i > sign && (digits.size() - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return out;
}

}  // namespace herdlab::jobs
