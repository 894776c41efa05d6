#include "http_server.h"

#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstring>
#include <iostream>
#include <stdexcept>

#include "responses.h"

namespace herdlab::server {

namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;
using boost::system::error_code;

struct HttpServer::Connection {
  Connection(tcp::socket s, const HttpLimits& limits) : socket(std::move(s)), timer(socket.get_executor()), reader(limits) {}
  // kHandling: a handler thread has it (the transport thread leaves its socket alone
  // until the handler hands it back); every other state is the transport thread's
  enum class State { kReading, kHandling, kWriting, kFeed, kClosing, kClosed } state = State::kReading;
  tcp::socket socket;
  net::steady_timer timer;
  RequestReader reader;
  std::list<ConnectionPtr>::iterator place;  // in connections_
  bool counted = true;  // towards max_connections (one refused at the limit is not)
  // no answer sent yet: never closed to make room (its client may be about to send, and
  // a newcomer is answered 503 rather than this one closed unanswered)
  bool first = true;
  bool idle = false;  // waiting for its next request, none of it received: may make room
  Clock::time_point idle_since;
  Clock::time_point idle_deadline;     // for the next request's first byte
  Clock::time_point request_deadline;  // for the rest of it, from its first byte
  unsigned epoch = 0;  // each wait armed has its own: a completion of an older one does nothing
  std::string out;     // being written
  bool writing = false;
  Clock::time_point write_since;
  // a lingering close
  std::size_t drained = 0;
  Clock::time_point linger_until;
  // an event stream
  std::shared_ptr<Feed> feed;
  Framing framing = Framing::kChunked;
  bool keep_alive = false;    // once it has ended
  bool turn_running = false;  // feed->next() runs on a handler thread
  bool news = false;          // woken while a turn or a write was under way: one more after it
  bool feed_ended = false;
};

namespace {

constexpr int kWriteTimeoutMs = 30000;

int msLeft(Clock::time_point deadline) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return static_cast<int>(std::clamp<long long>(ms, 0, 1 << 30));
}

// Sends everything before the deadline (poll + send: a reader that stalls is dropped).
bool sendAll(int fd, std::string_view data, Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(kWriteTimeoutMs)) {
  while (!data.empty()) {
    const int left = msLeft(deadline);
    if (left <= 0) return false;
    pollfd p{fd, POLLOUT, 0};
    const int pr = ::poll(&p, 1, left);
    if (pr < 0 && errno == EINTR) continue;
    if (pr <= 0 || (p.revents & (POLLERR | POLLHUP | POLLNVAL))) return false;
    const ssize_t n = ::send(fd, data.data(), data.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

// The client closed its end (or the connection broke): nobody reads an answer.
bool peerGone(int fd) {
  pollfd p{fd, POLLRDHUP, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR | POLLNVAL));
}

// Writes a streamed body: chunks for HTTP/1.1, the bare bytes for HTTP/1.0.
class SocketSink : public Sink {
 public:
  SocketSink(int fd, Framing framing, const std::atomic<bool>& stopping) : fd_(fd), framing_(framing), stopping_(stopping) {}
  bool write(std::string_view data) override {
    if (failed_ || data.empty()) return !failed_;
    failed_ = !sendAll(fd_, framing_ == Framing::kChunked ? std::string_view(chunk(data)) : data);
    return !failed_;
  }
  bool finish() { return !failed_ && (framing_ != Framing::kChunked || sendAll(fd_, kLastChunk)); }
  bool stopping() const override { return stopping_.load(); }

 private:
  int fd_;
  Framing framing_;
  const std::atomic<bool>& stopping_;
  bool failed_ = false;
};

// The open-file limit, raised to its hard limit (each connection takes a descriptor).
long raiseOpenFileLimit() {
  rlimit rl{};
  if (::getrlimit(RLIMIT_NOFILE, &rl) != 0) return 1024;
  if (rl.rlim_cur < rl.rlim_max) {
    rlimit want = rl;
    want.rlim_cur = rl.rlim_max;
    if (::setrlimit(RLIMIT_NOFILE, &want) == 0) rl = want;
  }
  return rl.rlim_cur == RLIM_INFINITY ? LONG_MAX : static_cast<long>(std::min<rlim_t>(rl.rlim_cur, LONG_MAX));
}

void setNice(int nice) {
  // a transport thread may yield the CPU to the simulation workers (Linux: per thread)
  if (nice != 0) ::setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice);
}

constexpr int kFeedThreads = 4;
// Descriptors kept from connections: the database (its read connections, about one per
// thread that reads, each with its log and shared-memory files), the dashboard's files, logs.
int descriptorsKept(const ServerOptions& o) { return 256 + 3 * (o.max_handlers + o.max_downloads + kFeedThreads); }
constexpr int kMaxRefused = 64;        // refused connections lingering at once (more: closed at once)
constexpr auto kLinger = std::chrono::seconds(2);
constexpr auto kFeedTick = std::chrono::seconds(1);

}  // namespace

net::ip::address resolveHost(const std::string& host) {
  boost::system::error_code ec;
  const net::ip::address address = net::ip::make_address(host, ec);
  if (!ec) return address;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (::getaddrinfo(host.c_str(), nullptr, &hints, &found) != 0 || !found)
    throw std::runtime_error("--host '" + host + "' is neither an IP address nor a name this machine resolves");
  std::optional<net::ip::address> v4, v6;
  for (const addrinfo* a = found; a; a = a->ai_next) {
    if (a->ai_family == AF_INET && !v4) {
      const auto* in = reinterpret_cast<const sockaddr_in*>(a->ai_addr);
      v4 = net::ip::address_v4(ntohl(in->sin_addr.s_addr));
    } else if (a->ai_family == AF_INET6 && !v6) {
      const auto* in6 = reinterpret_cast<const sockaddr_in6*>(a->ai_addr);
      net::ip::address_v6::bytes_type bytes;
      std::memcpy(bytes.data(), in6->sin6_addr.s6_addr, bytes.size());
      v6 = net::ip::address_v6(bytes);
    }
  }
  ::freeaddrinfo(found);
  if (v4) return *v4;
  if (v6) return *v6;
  throw std::runtime_error("--host '" + host + "' resolves to no IP address");
}

HttpServer::HttpServer(Api& api, ServerOptions options)
    : api_(api),
      options_(std::move(options)),
      max_connections_(options_.max_connections),
      handlers_(options_.max_handlers, 2, [nice = options_.connection_nice] { setNice(nice); }),
      downloads_(options_.max_downloads, 0, [nice = options_.connection_nice] { setNice(nice); }),
      feed_turns_(kFeedThreads, 1, [nice = options_.connection_nice] { setNice(nice); }) {}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  const long files = raiseOpenFileLimit();
  if (files - descriptorsKept(options_) < max_connections_) {
    max_connections_ = static_cast<int>(std::max<long>(1, files - descriptorsKept(options_)));
    std::cerr << "herdlab: at most " << max_connections_ << " open connections (the open-file limit is " << files << ")\n";
  }
  const net::ip::address address = resolveHost(options_.host);
  const tcp::endpoint endpoint(address, options_.port);
  error_code ec;
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("cannot listen on " + options_.host + ":" + std::to_string(options_.port) + ": " + ec.message());
  port_ = acceptor_.local_endpoint().port();
  work_.emplace(io_.get_executor());
  accept();
  io_thread_ = std::thread([this] {
    setNice(options_.connection_nice);
    io_.run();
  });
}

void HttpServer::accept() {
  acceptor_.async_accept([this](error_code ec, tcp::socket socket) {
    if (stopping_ || !acceptor_.is_open()) return;
    if (ec == net::error::no_descriptors || ec == net::error::no_buffer_space || ec == net::error::no_memory) {
      // out of descriptors: let some close first
      auto pause = std::make_shared<net::steady_timer>(io_, std::chrono::milliseconds(50));
      pause->async_wait([this, pause](error_code) { if (!stopping_) accept(); });
      return;
    }
    if (!ec) admit(std::move(socket));
    accept();
  });
}

void HttpServer::add(const ConnectionPtr& c) {
  c->place = connections_.insert(connections_.end(), c);
  (c->counted ? counted_ : refused_) += 1;
  std::lock_guard<std::mutex> lock(open_mutex_);
  open_ = connections_.size();
}

void HttpServer::admit(tcp::socket socket) {
  error_code ec;
  socket.set_option(tcp::no_delay(true), ec);
  socket.non_blocking(true, ec);
  if (counted_ >= max_connections_) {
    ConnectionPtr oldest_idle;
    for (const ConnectionPtr& c : connections_)
      if (c->counted && c->idle && c->state == Connection::State::kReading && (!oldest_idle || c->idle_since < oldest_idle->idle_since))
        oldest_idle = c;
    if (oldest_idle) {
      close(oldest_idle);  // the connection idle longest makes room (a keep-alive client just reconnects)
    } else {
      // every connection is busy: a well-formed 503, and a lingering close
      api_.metrics().count("connections", 503);
      const Response r = unavailable("all " + std::to_string(max_connections_) + " connections are busy; try again shortly", 1);
      std::string bytes = responseHead(r, 11, false, false).bytes + r.body;
      if (refused_ >= kMaxRefused) {
        // non-blocking: the answer fits the socket's buffer
        [[maybe_unused]] const ssize_t n = ::send(socket.native_handle(), bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
        socket.shutdown(tcp::socket::shutdown_send, ec);
        return;  // closed as `socket` goes
      }
      auto c = std::make_shared<Connection>(std::move(socket), options_.limits);
      c->counted = false;
      add(c);
      lingerClose(c, std::move(bytes));
      return;
    }
  }
  auto c = std::make_shared<Connection>(std::move(socket), options_.limits);
  add(c);
  readNext(c);
}

void HttpServer::close(const ConnectionPtr& c) {
  if (c->state == Connection::State::kClosed) return;
  c->state = Connection::State::kClosed;
  ++c->epoch;
  error_code ec;
  c->timer.cancel();
  c->socket.shutdown(tcp::socket::shutdown_both, ec);
  c->socket.close(ec);
  c->feed.reset();  // unsubscribes
  (c->counted ? counted_ : refused_) -= 1;
  connections_.erase(c->place);
  std::lock_guard<std::mutex> lock(open_mutex_);
  open_ = connections_.size();
  if (open_ == 0) all_closed_.notify_all();
}

void HttpServer::readNext(const ConnectionPtr& c) {
  if (c->state == Connection::State::kClosed) return;
  if (stopping_) return close(c);
  c->state = Connection::State::kReading;
  const auto now = Clock::now();
  c->idle_deadline = now + std::chrono::milliseconds(c->first ? options_.request_timeout_ms : options_.idle_timeout_ms);
  c->request_deadline = now + std::chrono::milliseconds(options_.request_timeout_ms);
  parse(c);
}

void HttpServer::parse(const ConnectionPtr& c) {
  RequestReader::Result in = c->reader.next();
  if (in.kind == RequestReader::Result::Kind::kError) return failAndClose(c, in.status, in.message);
  if (in.kind == RequestReader::Result::Kind::kNeedMore) {
    if (!c->reader.takeContinue()) return waitForBytes(c);
    return write(c, "HTTP/1.1 100 Continue\r\n\r\n", [this, c](bool sent) {
      if (!sent || stopping_) return close(c);
      waitForBytes(c);
    });
  }
  // a request: a handler thread answers it
  c->state = Connection::State::kHandling;
  c->idle = false;
  ++c->epoch;
  c->timer.cancel();
  auto request = std::make_shared<Request>(std::move(in.request));
  if (!handlers_.post([this, c, request, keep_alive = in.keep_alive] { handle(c, *request, keep_alive); })) {
    // no thread can answer it now (the system refuses one): a 503, not a crash
    c->state = Connection::State::kReading;
    const Response r = unavailable("the server cannot take on another request now; try again shortly", 1);
    lingerClose(c, responseHead(r, 11, false, false).bytes + r.body);
  }
}

void HttpServer::waitForBytes(const ConnectionPtr& c) {
  const bool started = c->reader.pending();
  const bool idle = !started && !c->first;
  if (idle && !c->idle) c->idle_since = Clock::now();
  c->idle = idle;
  waitReadable(c, started ? c->request_deadline : c->idle_deadline, &HttpServer::onReadable, &HttpServer::onRequestTimeout);
}

void HttpServer::waitReadable(const ConnectionPtr& c, Clock::time_point deadline, void (HttpServer::*on_readable)(const ConnectionPtr&),
                              void (HttpServer::*on_timeout)(const ConnectionPtr&)) {
  const unsigned e = ++c->epoch;
  c->timer.expires_at(deadline);
  c->timer.async_wait([this, c, e, on_timeout](error_code ec) {
    if (ec || c->epoch != e) return;
    ++c->epoch;
    error_code cancelled;
    c->socket.cancel(cancelled);
    (this->*on_timeout)(c);
  });
  c->socket.async_wait(tcp::socket::wait_read, [this, c, e, on_readable](error_code ec) {
    if (c->epoch != e) return;
    ++c->epoch;
    c->timer.cancel();
    if (ec) return close(c);
    (this->*on_readable)(c);
  });
}

void HttpServer::onReadable(const ConnectionPtr& c) {
  const std::size_t room = std::min(read_buffer_.size(), c->reader.room());
  if (room == 0) return close(c);
  error_code ec;
  const std::size_t n = c->socket.read_some(net::buffer(read_buffer_.data(), room), ec);
  if (ec == net::error::would_block || ec == net::error::try_again || ec == net::error::interrupted) return waitForBytes(c);
  if (ec || n == 0) return close(c);  // closed (or broken)
  if (!c->reader.pending()) c->request_deadline = Clock::now() + std::chrono::milliseconds(options_.request_timeout_ms);
  c->idle = false;
  c->reader.append(std::string_view(read_buffer_.data(), n));
  parse(c);
}

void HttpServer::onRequestTimeout(const ConnectionPtr& c) {
  if (c->reader.pending()) return failAndClose(c, 408, "the request did not arrive within " + std::to_string(options_.request_timeout_ms) + " ms");
  close(c);  // the client stayed silent
}

void HttpServer::write(const ConnectionPtr& c, std::string bytes, std::function<void(bool sent)> then) {
  c->out = std::move(bytes);
  c->writing = true;
  c->write_since = Clock::now();
  const bool timed = c->state != Connection::State::kFeed;  // a stream's ticks watch its writes
  const unsigned e = timed ? ++c->epoch : c->epoch;
  if (timed) {
    // a reader that stalls is dropped
    c->timer.expires_after(std::chrono::milliseconds(kWriteTimeoutMs));
    c->timer.async_wait([this, c, e](error_code ec) {
      if (!ec && c->epoch == e) close(c);
    });
  }
  net::async_write(c->socket, net::buffer(c->out), [this, c, timed, then = std::move(then)](error_code ec, std::size_t) {
    c->writing = false;
    if (c->state == Connection::State::kClosed) return;
    if (timed) {
      ++c->epoch;
      c->timer.cancel();
    }
    std::string().swap(c->out);
    then(!ec);
  });
}

void HttpServer::answered(const ConnectionPtr& c, bool keep_alive) {
  if (c->state == Connection::State::kClosed) return;
  c->first = false;
  if (!keep_alive) return close(c);
  readNext(c);
}

void HttpServer::lingerClose(const ConnectionPtr& c, std::string last_bytes) {
  c->state = Connection::State::kClosing;
  write(c, std::move(last_bytes), [this, c](bool sent) {
    if (!sent) return close(c);
    error_code ec;
    c->socket.shutdown(tcp::socket::shutdown_send, ec);
    c->linger_until = Clock::now() + kLinger;
    c->drained = 0;
    drain(c);
  });
}

void HttpServer::drain(const ConnectionPtr& c) { waitReadable(c, c->linger_until, &HttpServer::onDrainable, &HttpServer::close); }

void HttpServer::onDrainable(const ConnectionPtr& c) {
  error_code ec;
  const std::size_t n = c->socket.read_some(net::buffer(read_buffer_), ec);
  if (ec == net::error::would_block || ec == net::error::try_again || ec == net::error::interrupted) return drain(c);
  c->drained += n;
  if (ec || n == 0 || c->drained >= 4 * options_.limits.body_limit) return close(c);
  drain(c);
}

void HttpServer::failAndClose(const ConnectionPtr& c, int status, const std::string& message) {
  const Response r = errorResponse(status, message);
  api_.metrics().count("invalid", status);
  lingerClose(c, responseHead(r, 11, false, false).bytes + r.body);
}

void HttpServer::handle(const ConnectionPtr& c, Request& request, bool keep_alive) {
  // the transport thread leaves the socket alone until this hands it back (net::post)
  const int fd = c->socket.native_handle();
  try {
    request.abandoned = [this, fd] { return stopping_.load() || peerGone(fd); };
    const auto handling = Clock::now();
    Response r = api_.handle(request);
    const ResponseHead head = responseHead(r, request.version, request.method == "HEAD", keep_alive && !stopping_);
    if (head.body && r.feed) {
      net::post(io_, [this, c, head, feed = std::move(r.feed)] { startFeed(c, head, feed); });
      return;
    }
    if (head.body && r.stream) {
      // a download: on a thread of its own, so that a slow reader holds up no other request
      auto response = std::make_shared<Response>(std::move(r));
      if (!downloads_.post([this, c, response, head, handling] { sendStream(c, *response, head, handling); }))
        net::post(io_, [this, c] { close(c); });
      return;
    }
    std::string bytes = head.bytes;
    if (head.body) bytes += r.body;
    std::string().swap(r.body);
    // what the answer holds (a trial request's slot) goes once it has been sent
    net::post(io_, [this, c, bytes = std::move(bytes), keep = head.keep_alive, hold = std::move(r.hold), route = r.route, handling]() mutable {
      if (c->state == Connection::State::kClosed) return;
      c->state = Connection::State::kWriting;
      write(c, std::move(bytes), [this, c, keep, hold, route, handling](bool sent) {
        if (sent) api_.metrics().observe(route, std::chrono::duration<double>(Clock::now() - handling).count());
        answered(c, sent && keep);
      });
    });
  } catch (const std::exception& e) {
    logInternal(std::string("connection error: ") + e.what());
    net::post(io_, [this, c] { close(c); });
  }
}

void HttpServer::sendStream(const ConnectionPtr& c, Response& r, const ResponseHead& head, Clock::time_point handling) {
  // written at the client's pace (a write that stalls ends it); the transport thread leaves
  // the socket alone until this hands it back
  const int fd = c->socket.native_handle();
  bool ok = sendAll(fd, head.bytes);
  if (ok) {
    SocketSink sink(fd, head.framing, stopping_);
    try {
      r.stream(sink);
    } catch (const std::exception&) {
      ok = false;  // the client went away mid-stream, or the stream failed: cut it off
    }
    ok = ok && sink.finish();
  }
  if (ok) api_.metrics().observe(r.route, std::chrono::duration<double>(Clock::now() - handling).count());
  net::post(io_, [this, c, keep_alive = ok && head.keep_alive] { answered(c, keep_alive); });
}

void HttpServer::startFeed(const ConnectionPtr& c, const ResponseHead& head, std::shared_ptr<Feed> feed) {
  if (c->state == Connection::State::kClosed) return;
  c->state = Connection::State::kFeed;
  c->feed = std::move(feed);
  c->framing = head.framing;
  c->keep_alive = head.keep_alive;
  c->turn_running = c->news = c->feed_ended = false;
  ++c->epoch;  // the stream's: its ticks and its watch on the client
  c->feed->onWake([this, weak = std::weak_ptr<Connection>(c)] {
    net::post(io_, [this, weak] {
      if (const ConnectionPtr woken = weak.lock()) feedTurn(woken);
    });
  });
  write(c, head.bytes, [this, c](bool sent) {
    if (!sent) return close(c);
    feedTurn(c);
  });
  watchFeedClient(c);
  feedTick(c);
}

void HttpServer::feedTurn(const ConnectionPtr& c) {
  if (c->state != Connection::State::kFeed || c->feed_ended) return;
  if (c->turn_running || c->writing) {
    c->news = true;
    return;
  }
  c->turn_running = true;
  c->news = false;
  const bool queued = feed_turns_.post([this, c, feed = c->feed] {
    bool ended = false;
    std::string out;
    try {
      out = feed->next(stopping_.load(), ended);
    } catch (const std::exception& e) {
      logInternal(std::string("event stream error: ") + e.what());
      ended = true;
    }
    net::post(io_, [this, c, out = std::move(out), ended]() mutable { feedOutput(c, std::move(out), ended); });
  });
  if (!queued) close(c);  // no thread for it: the stream cannot go on
}

void HttpServer::feedOutput(const ConnectionPtr& c, std::string out, bool ended) {
  c->turn_running = false;
  if (c->state != Connection::State::kFeed) return;
  std::string bytes = c->framing == Framing::kChunked ? chunk(out) : std::move(out);
  if (ended) {
    c->feed_ended = true;
    if (c->framing == Framing::kChunked) bytes += kLastChunk;
  }
  if (bytes.empty()) {
    if (c->news) feedTurn(c);
    return;
  }
  write(c, std::move(bytes), [this, c, ended](bool sent) {
    if (!sent) return close(c);
    if (ended) return endFeed(c);
    if (c->news) feedTurn(c);
  });
}

void HttpServer::feedTick(const ConnectionPtr& c) {
  const unsigned e = c->epoch;
  c->timer.expires_after(kFeedTick);
  c->timer.async_wait([this, c, e](error_code ec) {
    if (ec || c->epoch != e || c->state != Connection::State::kFeed) return;
    // a client that stopped reading is dropped
    if (c->writing && Clock::now() - c->write_since > std::chrono::milliseconds(kWriteTimeoutMs)) return close(c);
    feedTurn(c);
    feedTick(c);
  });
}

void HttpServer::watchFeedClient(const ConnectionPtr& c) {
  // a client that closes is noticed at once; what it sends meanwhile (a pipelined
  // request) waits in its reader, up to the reader's bound
  const unsigned e = c->epoch;
  c->socket.async_wait(tcp::socket::wait_read, [this, c, e](error_code ec) {
    if (c->epoch != e || c->state != Connection::State::kFeed) return;
    if (ec) return close(c);
    const std::size_t room = std::min(read_buffer_.size(), c->reader.room());
    if (room == 0) return;  // full: the stream's writes notice a client that has gone
    const std::size_t n = c->socket.read_some(net::buffer(read_buffer_.data(), room), ec);
    if (ec == net::error::would_block || ec == net::error::try_again || ec == net::error::interrupted) return watchFeedClient(c);
    // the client has sent all it will (a half-close) but may still read: the stream goes
    // on, and its writes notice a client that has gone
    if (ec == net::error::eof || (!ec && n == 0)) return;
    if (ec) return close(c);
    c->reader.append(std::string_view(read_buffer_.data(), n));
    watchFeedClient(c);
  });
}

void HttpServer::endFeed(const ConnectionPtr& c) {
  c->feed.reset();
  ++c->epoch;
  c->timer.cancel();
  error_code ec;
  c->socket.cancel(ec);  // the watch on the client
  answered(c, c->keep_alive);
}

void HttpServer::beginStop() {
  error_code ec;
  acceptor_.close(ec);
  const std::list<ConnectionPtr> all = connections_;
  for (const ConnectionPtr& c : all) {
    if (c->state == Connection::State::kReading) close(c);  // waiting for a request: closed at once
    else if (c->state == Connection::State::kFeed) feedTurn(c);  // sends `end`
  }
}

void HttpServer::cutOff() {
  // every read and write on what still runs fails from now on, and every handler gives
  // up within its own bound (trial requests at once, a busy database's wait at most)
  const std::list<ConnectionPtr> all = connections_;
  for (const ConnectionPtr& c : all) {
    if (c->state == Connection::State::kHandling) ::shutdown(c->socket.native_handle(), SHUT_RDWR);
    else close(c);
  }
}

void HttpServer::stop() {
  if (stopping_.exchange(true)) return;
  if (!io_thread_.joinable()) {
    handlers_.join();
    downloads_.join();
    feed_turns_.join();
    return;
  }
  net::post(io_, [this] { beginStop(); });
  {
    std::unique_lock<std::mutex> lock(open_mutex_);
    all_closed_.wait_for(lock, std::chrono::milliseconds(options_.stop_grace_ms), [this] { return open_ == 0; });
  }
  // what still runs is cut off; its handlers hand their connections back, and they close
  for (;;) {
    net::post(io_, [this] { cutOff(); });
    std::unique_lock<std::mutex> lock(open_mutex_);
    if (all_closed_.wait_for(lock, std::chrono::seconds(1), [this] { return open_ == 0; })) break;
  }
  handlers_.join();
  downloads_.join();
  feed_turns_.join();
  work_.reset();
  io_thread_.join();
}

}  // namespace herdlab::server
