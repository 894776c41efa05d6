// Where the herdlab executable finds its data files (the dashboard, the presets as files,
// the Slurm job, docs/model.md): relative to the executable, never at a path baked in.
//
// Installed (`cmake --install build --prefix P`): P/bin/herdlab and P/share/herdlab/{web,
// presets, herdlab.sbatch}, P/share/doc/herdlab/model.md. Run from its build tree, the
// executable is BUILD/herdlab and its data files are those of the source tree.
#pragma once

#include <string>

namespace herdlab::cli {

// The folder of the running executable (from /proc/self/exe), empty if unknown.
std::string executableDir();

// The dashboard's folder for `herdlab serve` without --web: EXE/../share/herdlab/web if it
// holds index.html (installed); else, only when the executable is the one in its build
// tree, the source tree's web/; else empty (no dashboard).
std::string defaultWebDir();

}  // namespace herdlab::cli
