#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab import RESULTS.json --db FILE` to `app`; returns the function that executes it.
std::function<int()> addImportCommand(CLI::App& app);
}  // namespace herdlab::cli
