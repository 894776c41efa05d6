// Integration-test helpers: the real `herdlab serve` on 127.0.0.1 with a free port and a
// temporary database, and a small Beast HTTP client.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <map>
#include <optional>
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
// A change as the dashboard makes it: Content-Type: application/json, `json` may be "".
HttpReply httpChange(unsigned short port, const std::string& method, const std::string& target, const std::string& json = "",
                     const std::map<std::string, std::string>& headers = {});
// Sends raw bytes and returns whatever comes back until the server closes (or 10 s pass).
std::string rawExchange(unsigned short port, const std::string& bytes);

// A plain TCP connection to 127.0.0.1 (or `address`), for what an HTTP library would hide:
// exact bytes, a connection reset, half a request.
class RawConnection {
 public:
  // receive_buffer > 0: the socket's receive buffer (SO_RCVBUF) before it connects, so that
  // a client that does not read holds up the server's writes soon
  explicit RawConnection(unsigned short port, const std::string& address = "127.0.0.1", int receive_buffer = 0);
  ~RawConnection();
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;
  void send(const std::string& bytes);
  // Reads until `done(everything received)` holds, the server closes, or the deadline.
  const std::string& readUntil(const std::function<bool(const std::string&)>& done,
                               std::chrono::milliseconds timeout = std::chrono::seconds(10));
  const std::string& readToClose(std::chrono::milliseconds timeout = std::chrono::seconds(10));
  const std::string& received() const { return received_; }
  bool closed() const { return closed_; }  // the server closed (FIN or reset)
  bool reset() const { return reset_; }    // ... with a reset (ECONNRESET)
  void close();
  void shutdownWrite();  // a half-close: it sends no more, and still reads

 private:
  int fd_ = -1;
  std::string received_;
  bool closed_ = false, reset_ = false;
};

// One HTTP response parsed strictly (Beast) from the start of `bytes`: nullopt unless it
// is complete and well formed. `size`: how many bytes it took.
struct ParsedReply {
  HttpReply reply;
  std::size_t size = 0;
};
std::optional<ParsedReply> parseReply(const std::string& bytes, bool head = false);

// Polls `condition` every 10 ms until it holds or `timeout` passes; returns whether it held.
bool waitFor(const std::function<bool()>& condition, std::chrono::milliseconds timeout = std::chrono::seconds(30));

class ServerProcess {
 public:
  // Starts `herdlab serve --host HOST --port 0 --db DB --web WEB --worker-nice 19` plus
  // `extra` (which may give its own --worker-nice) and waits for the line that says where
  // it listens; `env` ("NAME=value") is added to its environment.
  ServerProcess(const std::string& db, const std::string& web, const std::vector<std::string>& extra = {},
                const std::string& host = "127.0.0.1", const std::vector<std::string>& env = {});
  ~ServerProcess();  // SIGKILL if still running
  unsigned short port() const { return port_; }
  // Sends the signal and waits for the exit (at most `seconds`); returns the exit code,
  // or 128 + signal, or -1 if it did not exit in time.
  int stop(int signal, int seconds = 10);
  // What it wrote on stderr so far (read now).
  const std::string& log();
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int err_fd_ = -1;
  unsigned short port_ = 0;
  std::string log_;
  void drainLog();
};

}  // namespace herdlab::testing
