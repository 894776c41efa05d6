// Validation problems, each at a JSON pointer (RFC 6901) into the document checked.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace herdlab::jobs {

struct Problem {
  std::string pointer;  // e.g. "/params/shepherds/2"
  std::string problem;  // what is wrong and what is allowed
};
using Problems = std::vector<Problem>;

// Thrown when a document is invalid; carries every problem found, not just the first.
class ValidationError : public std::runtime_error {
 public:
  explicit ValidationError(Problems problems);
  const Problems& problems() const { return problems_; }

 private:
  Problems problems_;
};

// A count for a message, its digits grouped: 300000 -> "300,000"
std::string thousands(double v);

// "/world" + "active.speed" -> "/world/active/speed"
std::string pointerFromDotted(const std::string& prefix, const std::string& dotted);

}  // namespace herdlab::jobs
