#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace herdlab::cli {
// Adds `herdlab backup DEST --db FILE` to `app`; returns the function that executes it.
std::function<int()> addBackupCommand(CLI::App& app);
}  // namespace herdlab::cli
