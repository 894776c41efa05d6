#include "cli_backup.h"

#include <unistd.h>

#include <cerrno>

#include <filesystem>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "herdlab/jobs/storage/storage.h"

namespace herdlab::cli {
namespace {

struct BackupFlags {
  std::string dest;
  std::string db = "data/herdlab.db";
};

int runBackup(const BackupFlags& f) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(f.db, ec)) {
    std::cerr << "herdlab backup: --db " << f.db << ": no such database file\n";
    return kExitUsage;
  }
  if (fs::exists(f.dest, ec) || fs::is_symlink(f.dest, ec)) {
    std::cerr << "herdlab backup: " << f.dest << " exists: herdlab backup does not overwrite a file; name a new one\n";
    return kExitUsage;
  }
  const fs::path parent = fs::path(f.dest).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec)) {
    std::cerr << "herdlab backup: " << f.dest << ": no such directory " << parent.string() << "\n";
    return kExitUsage;
  }
  // written beside DEST under another name, renamed when complete: DEST is a whole copy or absent
  const std::string partial = f.dest + ".partial-" + std::to_string(::getpid());
  auto clean = [&] {
    for (const char* suffix : {"", "-journal", "-wal", "-shm"}) fs::remove(partial + suffix, ec);
  };
  try {
    jobs::Storage::backup(f.db, partial);  // may be in use by herdlab serve or run: the copy is consistent
  } catch (const std::exception& e) {
    clean();
    std::cerr << "herdlab backup: " << e.what() << "\n";
    return kExitFailure;
  }
  // a hard link never replaces a file (a DEST made meanwhile stays); rename where links are not
  if (::link(partial.c_str(), f.dest.c_str()) != 0) {
    const int err = errno;
    if (err == EEXIST) {
      clean();
      std::cerr << "herdlab backup: " << f.dest << " exists: herdlab backup does not overwrite a file; name a new one\n";
      return kExitUsage;
    }
    fs::rename(partial, f.dest, ec);
    if (ec) {
      clean();
      std::cerr << "herdlab backup: cannot write " << f.dest << ": " << ec.message() << "\n";
      return kExitFailure;
    }
  }
  clean();
  std::cerr << "herdlab backup: " << f.db << " copied into " << f.dest << " (one file, opens alone)\n";
  return kExitOk;
}

}  // namespace

std::function<int()> addBackupCommand(CLI::App& app) {
  auto f = std::make_shared<BackupFlags>();
  CLI::App* cmd = app.add_subcommand("backup", "Copy a database, also while herdlab serve or run uses it, into one new file");
  cmd->add_option("dest", f->dest, "The copy to write (must not exist)")->required();
  cmd->add_option("--db", f->db, "The database to copy")->capture_default_str();
  return [f] { return runBackup(*f); };
}

}  // namespace herdlab::cli
