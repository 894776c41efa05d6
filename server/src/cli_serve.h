#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab serve` to `app`; returns the function that executes it once parsed.
std::function<int()> addServeCommand(CLI::App& app);
}  // namespace herdlab::cli
