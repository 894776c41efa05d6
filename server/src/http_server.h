// The HTTP/1.1 transport: an accept thread and one thread per connection (bounded),
// apart from the simulation workers, so a busy pool never slows the API. Sessions only
// move bytes (http_codec.h frames them); Api::handle decides everything.
#pragma once

#include <atomic>
#include <boost/asio/ip/address.hpp>
#include <condition_variable>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "api.h"
#include "http_codec.h"

namespace herdlab::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;      // 0: any free port (see port())
  // At most this many open connections. One more arriving closes the one idle longest
  // (waiting for a request); when none is idle it is answered 503 with Retry-After.
  int max_connections = 256;
  int request_timeout_ms = 10000;  // a request must arrive within this from its first byte
  int idle_timeout_ms = 30000;     // a keep-alive connection idle this long is closed
  int stop_grace_ms = 5000;        // at stop(), how long answers in progress may take to finish
  HttpLimits limits;
  int connection_nice = 0;         // niceness of connection threads (> 0: the simulation workers come first)
};

// --host: an IPv4 or IPv6 address, or a name (such as localhost) resolved to its first
// IPv4 address (else its first IPv6 one). Throws std::runtime_error naming it.
boost::asio::ip::address resolveHost(const std::string& host);

class HttpServer {
 public:
  HttpServer(Api& api, ServerOptions options);
  ~HttpServer();  // stop()
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;
  // Binds and listens (throws std::runtime_error naming the address on failure), then
  // accepts on a thread of its own.
  void start();
  unsigned short port() const { return port_; }
  // Stops accepting. Connections waiting for a request close at once; answers being
  // written finish, event streams send `end` and their last chunk, trial requests stop
  // (503), all within stop_grace_ms; what still runs then is cut off. Returns once every
  // connection's thread has ended, so nothing touches the Api afterwards.
  void stop();

 private:
  struct Connection;
  void acceptLoop();
  void admit(int fd);
  void session(Connection& c);
  // One request off the connection, or nullopt when it closes (after a 408 if a request
  // had started but did not arrive in time); every wait has a deadline and wakes at stop().
  std::optional<RequestReader::Result> receive(Connection& c, RequestReader& reader, bool first);
  // Api::handle's answer, framed and sent; whether the connection stays open.
  bool respond(int fd, Request& request, bool keep_alive);
  // An error answer, then a lingering close.
  void fail(int fd, int status, const std::string& message);
  void setIdle(Connection& c, bool idle);
  void reapFinished();
  bool allDoneLocked() const;  // under mutex_

  Api& api_;
  const ServerOptions options_;
  int listen_fd_ = -1;
  int stop_pipe_[2] = {-1, -1};  // stop() writes a byte: every poll() of every thread wakes
  unsigned short port_ = 0;
  std::thread acceptor_thread_;
  std::atomic<bool> stopping_{false};

  std::mutex mutex_;  // guards connections_, and each Connection's fd, idle, idle_since, evicted
  std::condition_variable connection_ended_;
  std::list<std::unique_ptr<Connection>> connections_;
  // answered 503 (every connection busy), being drained before they close; the accept
  // thread's own
  struct Rejected {
    int fd;
    std::chrono::steady_clock::time_point until;
  };
  std::vector<Rejected> rejected_;
};

}  // namespace herdlab::server
