#include "install_layout.h"

#include <filesystem>
#include <system_error>

// set by server/CMakeLists.txt: the build tree's executable folder and the source tree's
// web/ (used only by the executable that is still in that build tree)
#ifndef HERDLAB_BUILD_TREE_BIN_DIR
#define HERDLAB_BUILD_TREE_BIN_DIR ""
#endif
#ifndef HERDLAB_SOURCE_WEB_DIR
#define HERDLAB_SOURCE_WEB_DIR ""
#endif
// the installed dashboard, relative to the installed executable (GNUInstallDirs)
#ifndef HERDLAB_INSTALLED_WEB_DIR
#define HERDLAB_INSTALLED_WEB_DIR "../share/herdlab/web"
#endif

namespace herdlab::cli {

namespace fs = std::filesystem;

std::string executableDir() {
  std::error_code ec;
  const fs::path exe = fs::canonical("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::string defaultWebDir() {
  const std::string exe_dir = executableDir();
  if (exe_dir.empty()) return "";
  std::error_code ec;
  const fs::path installed = fs::path(exe_dir) / HERDLAB_INSTALLED_WEB_DIR;
  if (fs::is_regular_file(installed / "index.html", ec)) return fs::weakly_canonical(installed, ec).string();
  const std::string build_bin = HERDLAB_BUILD_TREE_BIN_DIR;
  if (!build_bin.empty() && fs::equivalent(fs::path(build_bin), fs::path(exe_dir), ec) && !ec)
    return HERDLAB_SOURCE_WEB_DIR;
  return "";
}

}  // namespace herdlab::cli
