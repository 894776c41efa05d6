// A command line that must be rejected, and the flag its message must name (CLI tests).
#pragma once

#include <gtest/gtest.h>

#include <cctype>
#include <ostream>
#include <string>
#include <vector>

namespace herdlab::testing {

struct BadFlag {
  std::vector<std::string> args;
  std::string named;
};

// how gtest and ctest show one: its arguments (otherwise its bytes, in hex)
inline void PrintTo(const BadFlag& flag, std::ostream* out) {
  for (const std::string& a : flag.args) *out << a << ' ';
  *out << "(names " << flag.named << ")";
}

// gtest parameter names: the index and the flag's letters ("3shepherds")
inline std::string badFlagName(const ::testing::TestParamInfo<BadFlag>& info) {
  std::string name = std::to_string(info.index);
  for (char c : info.param.named)
    if (std::isalnum(static_cast<unsigned char>(c))) name += c;
  return name;
}

}  // namespace herdlab::testing
