#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab evolve` to `app`; returns the function that executes it once parsed.
std::function<int()> addEvolveCommand(CLI::App& app);
}  // namespace herdlab::cli
