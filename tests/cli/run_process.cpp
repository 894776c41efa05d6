#include "run_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace herdlab::testing {

namespace {
ProcessResult runWithKill(const std::vector<std::string>& argv, const std::function<bool()>& should_kill);
}

ProcessResult runProcess(const std::vector<std::string>& argv) { return runWithKill(argv, {}); }
ProcessResult runProcessKilledWhen(const std::vector<std::string>& argv, const std::function<bool()>& should_kill) {
  return runWithKill(argv, should_kill);
}

namespace {

// SIGKILLs every live process of session `sid` until none is left (mpirun gives each rank a
// process group of its own, so a group kill would leave them running).
void killSession(pid_t sid) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (;;) {
    bool found = false;
    for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
      const std::string name = entry.path().filename();
      if (name.find_first_not_of("0123456789") != std::string::npos) continue;
      const pid_t pid = static_cast<pid_t>(std::stol(name));
      const std::optional<ProcessStat> stat = processStat(pid);
      if (!stat || stat->session != sid || stat->state == 'Z') continue;
      kill(pid, SIGKILL);
      found = true;
    }
    if (!found || std::chrono::steady_clock::now() > deadline) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

ProcessResult runWithKill(const std::vector<std::string>& argv, const std::function<bool()>& should_kill) {
  // close-on-exec: a process another thread starts meanwhile does not keep them open
  int out_pipe[2], err_pipe[2];
  if (pipe2(out_pipe, O_CLOEXEC) != 0 || pipe2(err_pipe, O_CLOEXEC) != 0) throw std::runtime_error("pipe");
  // made before the fork: the child of a process with other threads may call only what is
  // async-signal-safe until it execs (a malloc there can wait forever for a lock that a
  // thread of the parent held at the fork)
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork");
  if (pid == 0) {
    // it dies with the test (its thread waits here for as long as it runs)
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    setsid();  // its own session: a kill reaches every process it starts (mpirun's ranks too)
    dup2(out_pipe[1], 1);
    dup2(err_pipe[1], 2);
    execv(args[0], args.data());
    _exit(127);
  }
  close(out_pipe[1]);
  close(err_pipe[1]);
  ProcessResult r;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  int open_fds = 2;
  char buf[65536];
  bool killed = false;
  while (open_fds > 0) {
    if (should_kill && !killed && should_kill()) {
      kill(pid, SIGKILL);  // itself too, should it not have reached setsid()
      killSession(pid);
      killed = true;
    }
    const int ready = poll(fds, 2, should_kill && !killed ? 10 : -1);
    if (ready < 0) break;
    if (ready == 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP))) continue;
      const ssize_t n = read(fds[i].fd, buf, sizeof buf);
      if (n <= 0) {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      } else {
        (i == 0 ? r.out : r.err).append(buf, static_cast<std::size_t>(n));
      }
    }
  }
  int status = 0;
  waitpid(pid, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}
}  // namespace

std::optional<ProcessStat> processStat(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  const std::string stat((std::istreambuf_iterator<char>(in)), {});
  // pid (comm) state ppid pgrp session ...; comm may hold spaces and parentheses
  const std::size_t close = stat.rfind(')');
  if (!in || close == std::string::npos) return std::nullopt;
  std::istringstream rest(stat.substr(close + 1));
  ProcessStat out;
  long ppid = 0, pgrp = 0;
  if (!(rest >> out.state >> ppid >> pgrp >> out.session)) return std::nullopt;
  return out;
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace herdlab::testing
