// Runs a program and collects its exit code, stdout and stderr (tests only).
#pragma once

#include <sys/types.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "../temp_dir.h"  // makeTempDir

namespace herdlab::testing {

struct ProcessResult {
  int exit_code = -1;  // 128 + signal if killed
  std::string out, err;
};

ProcessResult runProcess(const std::vector<std::string>& argv);

// Starts the program in a session of its own and kills the session (the program and every
// process it started, e.g. mpirun's ranks) with SIGKILL as soon as `should_kill()` (asked
// every 10 ms) returns true, unless it exits first. exit_code is 128 + 9 if it was killed.
ProcessResult runProcessKilledWhen(const std::vector<std::string>& argv, const std::function<bool()>& should_kill);

// What /proc/<pid>/stat says of a process: its state ('R', 'S', 'Z' for a zombie, ...) and
// its session; nullopt once it is gone.
struct ProcessStat {
  char state = 0;
  long session = 0;
};
std::optional<ProcessStat> processStat(pid_t pid);

std::string readFile(const std::string& path);

}  // namespace herdlab::testing
