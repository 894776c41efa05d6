// What every `herdlab` subcommand shares: exit codes and turning validation problems
// (JSON pointers) into messages that name the command-line flag.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "herdlab/jobs/spec/problems.h"

namespace herdlab::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a run failed (I/O, simulation)
inline constexpr int kExitUsage = 2;    // bad flag or value

// Maps a pointer prefix ("/world/active/speed") to the flag that sets it.
using FlagMap = std::map<std::string, std::string>;

// Prints "herdlab CMD: FLAG: problem" for each problem to stderr.
void printProblems(const std::string& command, const jobs::Problems& problems, const FlagMap& flags);

// A CLI11 check that an option is a whole number in [min, max], written as digits (no
// sign, no fraction): CLI11's own conversion clamps 2^64 to 2^64 - 1, so that two different
// seeds gave one run, and its number checks print the range as a 300-digit double.
CLI::Validator wholeNumber(std::uint64_t min, std::uint64_t max = std::numeric_limits<std::uint64_t>::max());

// Reads a JSON file; prints "herdlab CMD: cannot read PATH" (or "is not valid JSON") and
// returns nullopt on failure.
std::optional<nlohmann::json> readJsonFile(const std::string& command, const std::string& path);

}  // namespace herdlab::cli
