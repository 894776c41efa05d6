#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab run SPEC.json` to `app`; returns the function that executes it once parsed.
std::function<int()> addRunCommand(CLI::App& app);
// Adds `herdlab resume ID`: the same, for an experiment already in the database.
std::function<int()> addResumeCommand(CLI::App& app);
}  // namespace herdlab::cli
