// The HTTP/1.1 transport, on Asio: one thread waits on every connection at once (idle
// keep-alive connections and event streams hold no thread), and a bounded set of threads
// (task_threads.h) runs Api::handle and the streamed downloads, apart from the simulation
// workers, so a busy pool never slows the API. The transport only moves bytes
// (http_codec.h frames them); Api::handle decides everything.
#pragma once

#include <array>
#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <condition_variable>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "api.h"
#include "http_codec.h"
#include "task_threads.h"

namespace herdlab::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;      // 0: any free port (see port())
  // At most this many open connections (and no more than the open-file limit allows, which
  // start() raises to its hard limit). One more arriving closes the one idle longest
  // (waiting for its next request); when none is idle it is answered 503 with Retry-After.
  int max_connections = 10000;
  // Requests answered at once (a thread each, made as needed); more wait for a thread.
  // Event streams hold none while they wait for news.
  int max_handlers = 64;
  // Streamed downloads (the CSV files) sent at once, on threads of their own, so that slow
  // readers of large files never hold up other requests; more wait their turn.
  int max_downloads = 16;
  int request_timeout_ms = 10000;  // a request must arrive within this from its first byte
  int idle_timeout_ms = 30000;     // a keep-alive connection idle this long is closed
  int stop_grace_ms = 5000;        // at stop(), how long answers in progress may take to finish
  HttpLimits limits;
  int connection_nice = 0;         // niceness of the transport's threads (> 0: the simulation workers come first)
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
  // serves on threads of its own.
  void start();
  unsigned short port() const { return port_; }
  int maxConnections() const { return max_connections_; }  // after start(): as the open-file limit allows
  // Stops accepting. Connections waiting for a request close at once; answers being
  // written finish, event streams send `end` and their last chunk, trial requests stop
  // (503), all within stop_grace_ms; what still runs then is cut off. Returns once every
  // connection has closed and every thread has ended, so nothing touches the Api afterwards.
  void stop();

 private:
  struct Connection;
  using ConnectionPtr = std::shared_ptr<Connection>;
  // the transport's thread (io_)
  void accept();
  void admit(boost::asio::ip::tcp::socket socket);
  void add(const ConnectionPtr& c);
  void close(const ConnectionPtr& c);
  // reading a request: parse what is buffered, else wait for more (each wait has a deadline)
  void readNext(const ConnectionPtr& c);
  void parse(const ConnectionPtr& c);
  void waitForBytes(const ConnectionPtr& c);
  void onReadable(const ConnectionPtr& c);
  // on_readable or on_timeout, whichever comes first (the other then does nothing)
  void waitReadable(const ConnectionPtr& c, std::chrono::steady_clock::time_point deadline,
                    void (HttpServer::*on_readable)(const ConnectionPtr&), void (HttpServer::*on_timeout)(const ConnectionPtr&));
  void onRequestTimeout(const ConnectionPtr& c);
  // writing: every byte, or then(false)
  void write(const ConnectionPtr& c, std::string bytes, std::function<void(bool sent)> then);
  void answered(const ConnectionPtr& c, bool keep_alive);
  // an error answer, then a lingering close: what the client still sends is taken (and
  // dropped) for a moment, so that it reads the answer instead of a connection reset
  void lingerClose(const ConnectionPtr& c, std::string last_bytes);
  void drain(const ConnectionPtr& c);
  void onDrainable(const ConnectionPtr& c);
  void failAndClose(const ConnectionPtr& c, int status, const std::string& message);
  // an event stream: its head, then what the feed gives, until it ends or the client goes
  void startFeed(const ConnectionPtr& c, const ResponseHead& head, std::shared_ptr<Feed> feed);
  void feedTurn(const ConnectionPtr& c);
  void feedOutput(const ConnectionPtr& c, std::string out, bool ended);
  void feedTick(const ConnectionPtr& c);
  void watchFeedClient(const ConnectionPtr& c);
  void endFeed(const ConnectionPtr& c);
  void beginStop();
  void cutOff();
  // a handler thread (handlers_)
  void handle(const ConnectionPtr& c, Request& request, bool keep_alive);
  // a download thread (downloads_): a streamed body, at the client's pace
  void sendStream(const ConnectionPtr& c, Response& r, const ResponseHead& head, std::chrono::steady_clock::time_point handling);

  Api& api_;
  const ServerOptions options_;
  int max_connections_;
  unsigned short port_ = 0;
  std::atomic<bool> stopping_{false};
  boost::asio::io_context io_{1};
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work_;
  boost::asio::ip::tcp::acceptor acceptor_{io_};
  std::thread io_thread_;
  TaskThreads handlers_;     // Api::handle
  TaskThreads downloads_;    // streamed bodies
  TaskThreads feed_turns_;   // event streams' Feed::next (short: a database read at most)
  std::array<char, 65536> read_buffer_{};  // the transport thread's (every read goes through it)

  std::list<ConnectionPtr> connections_;  // the transport thread's
  int counted_ = 0;   // of them, those that count towards max_connections (not the refused)
  int refused_ = 0;   // answered 503 at the limit, closing
  std::mutex open_mutex_;  // guards open_, for stop()
  std::condition_variable all_closed_;
  std::size_t open_ = 0;  // connections_.size(), as stop() sees it
};

}  // namespace herdlab::server
