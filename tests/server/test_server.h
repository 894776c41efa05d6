// Integration-test helpers: the real `herdlab serve` on 127.0.0.1 with a free port and a
// temporary database, and a small Beast HTTP client.
#pragma once

#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

namespace herdlab::testing {

struct HttpReply {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

// One request on a fresh connection (bounded: a 60 s socket timeout).
HttpReply httpRequest(unsigned short port, const std::string& method, const std::string& target,
                      const std::string& body = "", const std::map<std::string, std::string>& headers = {});
inline HttpReply httpGet(unsigned short port, const std::string& target) { return httpRequest(port, "GET", target); }
HttpReply httpPostJson(unsigned short port, const std::string& target, const std::string& json,
                       const std::map<std::string, std::string>& headers = {});
// Sends raw bytes and returns whatever comes back until the server closes (or 10 s pass).
std::string rawExchange(unsigned short port, const std::string& bytes);

class ServerProcess {
 public:
  // Starts `herdlab serve --port 0 --db DB --web WEB` plus `extra` and waits for the
  // line that says where it listens.
  ServerProcess(const std::string& db, const std::string& web, const std::vector<std::string>& extra = {});
  ~ServerProcess();  // SIGKILL if still running
  unsigned short port() const { return port_; }
  // Sends the signal and waits for the exit (at most `seconds`); returns the exit code,
  // or 128 + signal, or -1 if it did not exit in time.
  int stop(int signal, int seconds = 10);
  const std::string& log() const { return log_; }

 private:
  pid_t pid_ = -1;
  int err_fd_ = -1;
  unsigned short port_ = 0;
  std::string log_;
};

}  // namespace herdlab::testing
