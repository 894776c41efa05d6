#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab simulate` to `app`; returns the function that executes it once parsed.
std::function<int()> addSimulateCommand(CLI::App& app);
}  // namespace herdlab::cli
