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

}  // namespace herdlab::jobs
