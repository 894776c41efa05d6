// The HTTP/1.1 transport on Boost.Beast: an accept thread and one thread per connection
// (bounded), apart from the simulation workers, so a busy pool never slows the API.
// Sessions only move bytes; Api::handle decides everything.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "api.h"

namespace herdlab::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;          // 0: any free port (see port())
  int max_connections = 256;           // more are answered 503 and closed
  int request_timeout_ms = 10000;      // the whole request must arrive within this
  int idle_timeout_ms = 30000;         // a keep-alive connection idle this long is closed
  std::size_t header_limit = 16 * 1024;
  std::size_t body_limit = 1024 * 1024;  // 1 MiB: larger bodies get 413
  int connection_nice = 0;             // niceness of connection threads (> 0: the simulation workers come first)
};

class HttpServer {
 public:
  HttpServer(Api& api, ServerOptions options);
  ~HttpServer();
  // Binds and listens (throws std::runtime_error naming the address on failure), then
  // accepts on a thread of its own.
  void start();
  unsigned short port() const { return port_; }
  // Stops accepting, closes open connections (streams end), and waits for their threads.
  void stop();

 private:
  struct Impl;
  void acceptLoop();
  void session(int fd);
  Api& api_;
  ServerOptions options_;
  std::unique_ptr<Impl> impl_;
  unsigned short port_ = 0;
  std::thread acceptor_thread_;
  std::atomic<bool> stopping_{false};
  std::mutex mutex_;
  std::condition_variable sessions_done_;
  std::set<int> open_fds_;
  int sessions_ = 0;
};

}  // namespace herdlab::server
