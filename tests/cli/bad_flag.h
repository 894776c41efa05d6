// A command line that must be rejected, and the flag its message must name (CLI tests).
#pragma once

#include <gtest/gtest.h>

#include <cctype>
#include <string>
#include <vector>

namespace herdlab::testing {

struct BadFlag {
  std::vector<std::string> args;
  std::string named;
};

// gtest parameter names: the index and the flag's letters ("3shepherds")
inline std::string badFlagName(const ::testing::TestParamInfo<BadFlag>& info) {
  std::string name = std::to_string(info.index);
  for (char c : info.param.named)
    if (std::isalnum(static_cast<unsigned char>(c))) name += c;
  return name;
}

}  // namespace herdlab::testing
