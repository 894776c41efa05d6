// Runs a program and collects its exit code, stdout and stderr (tests only).
#pragma once

#include <string>
#include <vector>

namespace herdlab::testing {

struct ProcessResult {
  int exit_code = -1;  // 128 + signal if killed
  std::string out, err;
};

ProcessResult runProcess(const std::vector<std::string>& argv);

// Starts the program and kills it with SIGKILL after `kill_after_ms` milliseconds, unless it
// exits first. exit_code is 128 + 9 if it was killed.
ProcessResult runProcessKilledAfter(const std::vector<std::string>& argv, int kill_after_ms);

// A fresh empty directory under the system's temporary directory.
std::string makeTempDir();

std::string readFile(const std::string& path);

}  // namespace herdlab::testing
