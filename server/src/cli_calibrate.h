#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab calibrate [--db FILE]` to `app`; returns the function that executes it.
std::function<int()> addCalibrateCommand(CLI::App& app);
}  // namespace herdlab::cli
