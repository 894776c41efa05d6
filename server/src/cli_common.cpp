#include "cli_common.h"

#include <fstream>
#include <iostream>
#include <sstream>

namespace herdlab::cli {

void printProblems(const std::string& command, const jobs::Problems& problems, const FlagMap& flags) {
  for (const jobs::Problem& p : problems) {
    // the longest pointer prefix that a flag sets names the flag
    std::string name = p.pointer.empty() ? "input" : p.pointer;
    std::size_t best = 0;
    for (const auto& [prefix, flag] : flags) {
      const bool match = p.pointer == prefix ||
                         (p.pointer.rfind(prefix, 0) == 0 && p.pointer.size() > prefix.size() &&
                          p.pointer[prefix.size()] == '/');
      if (match && prefix.size() > best) {
        best = prefix.size();
        name = flag;
      }
    }
    std::cerr << "herdlab " << command << ": " << name << ": " << p.problem << "\n";
  }
}

std::optional<nlohmann::json> readJsonFile(const std::string& command, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "herdlab " << command << ": cannot read " << path << "\n";
    return std::nullopt;
  }
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (j.is_discarded()) {
    std::cerr << "herdlab " << command << ": " << path << " is not valid JSON\n";
    return std::nullopt;
  }
  return j;
}

}  // namespace herdlab::cli
