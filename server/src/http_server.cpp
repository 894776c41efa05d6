#include "http_server.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/ip/tcp.hpp>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include "responses.h"

namespace herdlab::server {

namespace net = boost::asio;
using Clock = std::chrono::steady_clock;

struct HttpServer::Connection {
  int fd = -1;          // closed by its own thread as it ends, under mutex_
  std::thread thread;   // set under mutex_ before the thread can end
  // waiting for its next request after an answer, nothing of it received yet: may be
  // closed to make room (a connection that has not had its first answer never is: its
  // client may be about to send, and is answered 503 rather than closed unanswered)
  bool idle = false;
  Clock::time_point idle_since = Clock::now();
  bool evicted = false;  // closed to make room for a new connection
  bool done = false;     // its thread has ended (join it)
};

namespace {

constexpr int kWriteTimeoutMs = 30000;
constexpr std::size_t kMaxRejected = 64;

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

// An error answer, then a lingering close: take (and drop) what the client still sends
// for a moment, so that it reads this answer instead of a connection reset.
void answerAndClose(int fd, const Response& r, std::size_t drain_limit) {
  const ResponseHead h = responseHead(r, 11, false, false);
  sendAll(fd, h.bytes + r.body);
  ::shutdown(fd, SHUT_WR);
  const auto until = Clock::now() + std::chrono::seconds(2);
  std::size_t drained = 0;
  char sink[16384];
  while (drained < drain_limit && msLeft(until) > 0) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, msLeft(until)) <= 0) break;
    const ssize_t n = ::recv(fd, sink, sizeof sink, MSG_DONTWAIT);
    if (n <= 0) break;
    drained += static_cast<std::size_t>(n);
  }
}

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

HttpServer::HttpServer(Api& api, ServerOptions options) : api_(api), options_(std::move(options)) {}

HttpServer::~HttpServer() {
  stop();
  for (int fd : stop_pipe_)
    if (fd >= 0) ::close(fd);
}

void HttpServer::start() {
  const net::ip::address address = resolveHost(options_.host);
  const bool v6 = address.is_v6();
  listen_fd_ = ::socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(std::string("cannot open a socket: ") + std::strerror(errno));
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const net::ip::tcp::endpoint endpoint(address, options_.port);
  if (::bind(listen_fd_, endpoint.data(), static_cast<socklen_t>(endpoint.size())) != 0 || ::listen(listen_fd_, SOMAXCONN) != 0)
    throw std::runtime_error("cannot listen on " + options_.host + ":" + std::to_string(options_.port) + ": " + std::strerror(errno));
  net::ip::tcp::endpoint bound;
  socklen_t len = static_cast<socklen_t>(bound.capacity());
  ::getsockname(listen_fd_, bound.data(), &len);
  bound.resize(len);
  port_ = bound.port();
  if (::pipe2(stop_pipe_, O_CLOEXEC) != 0) throw std::runtime_error(std::string("cannot make a pipe: ") + std::strerror(errno));
  acceptor_thread_ = std::thread([this] { acceptLoop(); });
}

void HttpServer::acceptLoop() {
  for (;;) {
    reapFinished();
    std::vector<pollfd> fds = {{listen_fd_, POLLIN, 0}, {stop_pipe_[0], POLLIN, 0}};
    int timeout = 1000;
    for (const Rejected& r : rejected_) {
      fds.push_back({r.fd, POLLIN, 0});
      timeout = std::min(timeout, msLeft(r.until));
    }
    if (::poll(fds.data(), fds.size(), timeout) < 0 && errno != EINTR) break;
    if (stopping_) break;
    // the rejected: drained until they close or their time is up
    for (std::size_t i = rejected_.size(); i-- > 0;) {
      Rejected& r = rejected_[i];
      bool close_it = msLeft(r.until) <= 0;
      if (fds[2 + i].revents) {
        char sink[4096];
        const ssize_t n = ::recv(r.fd, sink, sizeof sink, MSG_DONTWAIT);
        close_it = close_it || n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR);
      }
      if (close_it) {
        ::close(r.fd);
        rejected_.erase(rejected_.begin() + static_cast<long>(i));
      }
    }
    if (!(fds[0].revents & POLLIN)) continue;
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));  // out of descriptors: let some close
      continue;
    }
    admit(fd);
  }
  for (const Rejected& r : rejected_) ::close(r.fd);
  rejected_.clear();
}

void HttpServer::admit(int fd) {
  std::unique_lock<std::mutex> lock(mutex_);
  int open = 0;
  Connection* oldest_idle = nullptr;
  for (const auto& c : connections_) {
    if (c->done || c->evicted) continue;
    ++open;
    if (c->idle && (!oldest_idle || c->idle_since < oldest_idle->idle_since)) oldest_idle = c.get();
  }
  if (open >= options_.max_connections) {
    if (oldest_idle) {
      // the connection idle longest makes room (a keep-alive client just reconnects)
      oldest_idle->evicted = true;
      ::shutdown(oldest_idle->fd, SHUT_RDWR);
    } else {
      // every connection is busy: a well-formed 503, and a lingering close from this
      // thread (non-blocking: the answer fits the socket's buffer)
      lock.unlock();
      Response r = unavailable("all " + std::to_string(options_.max_connections) + " connections are busy; try again shortly", 1);
      const ResponseHead h = responseHead(r, 11, false, false);
      const std::string bytes = h.bytes + r.body;
      [[maybe_unused]] const ssize_t n = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::shutdown(fd, SHUT_WR);
      api_.metrics().count("connections", 503);
      if (rejected_.size() < kMaxRejected) rejected_.push_back({fd, Clock::now() + std::chrono::seconds(2)});
      else ::close(fd);
      return;
    }
  }
  connections_.push_back(std::make_unique<Connection>());
  Connection& c = *connections_.back();
  c.fd = fd;
  c.thread = std::thread([this, &c] {
    try {
      session(c);
    } catch (const std::exception& e) {
      logInternal(std::string("connection error: ") + e.what());
    }
    std::lock_guard<std::mutex> l(mutex_);
    ::close(c.fd);
    c.fd = -1;
    c.done = true;
    connection_ended_.notify_all();
  });
}

void HttpServer::setIdle(Connection& c, bool idle) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (idle && !c.idle) c.idle_since = Clock::now();
  c.idle = idle;
}

void HttpServer::reapFinished() {
  std::list<std::unique_ptr<Connection>> finished;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = connections_.begin(); it != connections_.end();) {
      auto next = std::next(it);
      if ((*it)->done) finished.splice(finished.end(), connections_, it);
      it = next;
    }
  }
  for (auto& c : finished) c->thread.join();
}

bool HttpServer::allDoneLocked() const {
  return std::all_of(connections_.begin(), connections_.end(), [](const auto& c) { return c->done; });
}

void HttpServer::session(Connection& c) {
  const int fd = c.fd;  // stays open while this thread runs (only it closes it)
  // a connection thread may yield the CPU to the simulation workers (Linux: per thread)
  if (options_.connection_nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.connection_nice);
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  RequestReader reader(options_.limits);
  bool first = true;
  while (!stopping_) {
    std::optional<RequestReader::Result> in = receive(c, reader, first);
    if (!in) return;
    first = false;
    if (in->kind == RequestReader::Result::Kind::kError) return fail(fd, in->status, in->message);
    if (!respond(fd, in->request, in->keep_alive)) return;
  }
}

void HttpServer::fail(int fd, int status, const std::string& message) {
  answerAndClose(fd, errorResponse(status, message), 4 * options_.limits.body_limit);
  api_.metrics().count("invalid", status);
}

std::optional<RequestReader::Result> HttpServer::receive(Connection& c, RequestReader& reader, bool first) {
  const int fd = c.fd;
  // plain descriptors and poll(), so that every wait has a deadline and wakes at stop()
  RequestReader::Result in = reader.next();
  if (in.kind == RequestReader::Result::Kind::kNeedMore && reader.takeContinue() && !sendAll(fd, "HTTP/1.1 100 Continue\r\n\r\n"))
    return std::nullopt;
  const auto idle_deadline = Clock::now() + std::chrono::milliseconds(first ? options_.request_timeout_ms : options_.idle_timeout_ms);
  auto request_deadline = Clock::now() + std::chrono::milliseconds(options_.request_timeout_ms);
  while (in.kind == RequestReader::Result::Kind::kNeedMore) {
    const bool started = reader.pending();
    setIdle(c, !started && !first);
    pollfd p[2] = {{fd, POLLIN, 0}, {stop_pipe_[0], POLLIN, 0}};
    const int pr = ::poll(p, 2, msLeft(started ? request_deadline : idle_deadline));
    if (stopping_) return std::nullopt;
    if (pr < 0 && errno == EINTR) continue;
    if (pr < 0) return std::nullopt;
    if (pr == 0) {
      if (started) fail(fd, 408, "the request did not arrive within " + std::to_string(options_.request_timeout_ms) + " ms");
      return std::nullopt;  // the client stayed silent: close
    }
    char buf[16384];
    const ssize_t n = ::recv(fd, buf, std::min(sizeof buf, reader.room()), MSG_DONTWAIT);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
    if (n <= 0) return std::nullopt;  // closed (or evicted)
    if (!started) request_deadline = Clock::now() + std::chrono::milliseconds(options_.request_timeout_ms);
    setIdle(c, false);
    reader.append(std::string_view(buf, static_cast<std::size_t>(n)));
    in = reader.next();
    if (in.kind == RequestReader::Result::Kind::kNeedMore && reader.takeContinue() && !sendAll(fd, "HTTP/1.1 100 Continue\r\n\r\n"))
      return std::nullopt;
  }
  return in;
}

bool HttpServer::respond(int fd, Request& request, bool keep_alive) {
  // Api::handle decides the answer; this only frames and sends it
  request.abandoned = [this, fd] { return stopping_.load() || peerGone(fd); };
  const auto handling = Clock::now();
  Response r = api_.handle(request);
  const ResponseHead head = responseHead(r, request.version, request.method == "HEAD", keep_alive && !stopping_);
  if (!sendAll(fd, head.bytes)) return false;
  if (head.body && r.stream) {
    SocketSink sink(fd, head.framing, stopping_);
    try {
      r.stream(sink);
    } catch (const std::exception&) {
      return false;  // the client went away mid-stream, or the stream failed: cut it off
    }
    if (!sink.finish()) return false;
  } else if (head.body && !sendAll(fd, r.body)) {
    return false;
  }
  api_.metrics().observe(r.route, std::chrono::duration<double>(Clock::now() - handling).count());
  return head.keep_alive;
}

void HttpServer::stop() {
  if (stopping_.exchange(true)) return;
  if (stop_pipe_[1] >= 0) {
    [[maybe_unused]] const ssize_t n = ::write(stop_pipe_[1], "x", 1);
  }
  if (acceptor_thread_.joinable()) acceptor_thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    // idle connections have left; answers and streams end themselves within the grace
    connection_ended_.wait_for(lock, std::chrono::milliseconds(options_.stop_grace_ms), [this] { return allDoneLocked(); });
    // what still runs is cut off: every read and write on it fails from now on, and every
    // handler gives up within its own bound (trial requests at once, a busy database's
    // wait at most), so this wait ends
    for (const auto& c : connections_)
      if (c->fd >= 0) ::shutdown(c->fd, SHUT_RDWR);
    connection_ended_.wait(lock, [this] { return allDoneLocked(); });
  }
  reapFinished();
}

}  // namespace herdlab::server
