#include "cli_common.h"

#include <charconv>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "herdlab/jobs/spec/json_reader.h"

namespace herdlab::cli {

void printProblems(const std::string& command, const jobs::Problems& problems, const FlagMap& flags) {
  for (const jobs::Problem& p : problems) {
    // the longest pointer prefix that a flag sets names the flag
    // (with the field's pointer if the flag sets more than that field, as --world does)
    std::string name = p.pointer.empty() ? "input" : p.pointer;
    std::size_t best = 0;
    for (const auto& [prefix, flag] : flags) {
      const bool exact = p.pointer == prefix;
      const bool inside = p.pointer.rfind(prefix, 0) == 0 && p.pointer.size() > prefix.size() && p.pointer[prefix.size()] == '/';
      if ((exact || inside) && prefix.size() > best) {
        best = prefix.size();
        name = exact ? flag : flag + ": " + p.pointer;
      }
    }
    std::cerr << "herdlab " << command << ": " << name << ": " << p.problem << "\n";
  }
}

CLI::Validator wholeNumber(std::uint64_t min, std::uint64_t max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        std::uint64_t v = 0;
        const char* end = text.data() + text.size();
        const auto [stop, ec] = std::from_chars(text.data(), end, v);
        if (text.empty() || ec != std::errc() || stop != end || v < min || v > max)
          return "must be a whole number from " + std::to_string(min) + " to " + std::to_string(max) + ", got " + text;
        return {};
      },
      "UINT");
}

std::optional<nlohmann::json> readJsonFile(const std::string& command, const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    std::cerr << "herdlab " << command << ": " << path << " is a folder, not a JSON file\n";
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "herdlab " << command << ": cannot read " << path << "\n";
    return std::nullopt;
  }
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = jobs::parseJsonDocument(text.str());
  } catch (const jobs::ValidationError& e) {
    for (const jobs::Problem& p : e.problems()) std::cerr << "herdlab " << command << ": " << path << ": " << p.pointer << ": " << p.problem << "\n";
    return std::nullopt;
  }
  if (j.is_discarded()) {
    std::cerr << "herdlab " << command << ": " << path << " is not valid JSON\n";
    return std::nullopt;
  }
  return j;
}

}  // namespace herdlab::cli
