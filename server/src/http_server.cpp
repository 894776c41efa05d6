#include "http_server.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace herdlab::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

struct HttpServer::Impl {
  net::io_context io;
  tcp::acceptor acceptor{io};
};

namespace {

int msLeft(Clock::time_point deadline) {
  return static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
}

// Sends everything before the deadline (poll + send: a reader that stalls is dropped).
bool sendAll(int fd, std::string_view data, Clock::time_point deadline) {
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

constexpr int kWriteTimeoutMs = 30000;

// Writes chunks of a streamed body (chunked transfer encoding).
class SocketSink : public Sink {
 public:
  SocketSink(int fd, const std::atomic<bool>& stopping) : fd_(fd), stopping_(stopping) {}
  bool write(std::string_view data) override {
    if (failed_ || data.empty()) return !failed_;
    char size[24];
    std::snprintf(size, sizeof size, "%zx\r\n", data.size());
    const auto deadline = Clock::now() + std::chrono::milliseconds(kWriteTimeoutMs);
    failed_ = !(sendAll(fd_, size, deadline) && sendAll(fd_, data, deadline) && sendAll(fd_, "\r\n", deadline));
    return !failed_;
  }
  bool finish() { return !failed_ && sendAll(fd_, "0\r\n\r\n", Clock::now() + std::chrono::milliseconds(kWriteTimeoutMs)); }
  bool stopping() const override { return stopping_.load(); }
  bool failed() const { return failed_; }

 private:
  int fd_;
  const std::atomic<bool>& stopping_;
  bool failed_ = false;
};

template <class Body>
void addHeaders(http::response<Body>& res, const Response& r) {
  res.set(http::field::server, "herdlab");
  if (!r.content_type.empty()) res.set(http::field::content_type, r.content_type);
  for (const auto& [k, v] : r.headers) res.set(k, v);
}

template <class Message>
std::string serialize(const Message& m) {
  std::ostringstream o;
  o << m;
  return o.str();
}

}  // namespace

HttpServer::HttpServer(Api& api, ServerOptions options) : api_(api), options_(std::move(options)), impl_(std::make_unique<Impl>()) {}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  beast::error_code ec;
  const auto address = net::ip::make_address(options_.host, ec);
  if (ec) throw std::runtime_error("invalid --host '" + options_.host + "': " + ec.message());
  const tcp::endpoint endpoint(address, options_.port);
  tcp::acceptor& a = impl_->acceptor;
  a.open(endpoint.protocol(), ec);
  if (!ec) a.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) a.bind(endpoint, ec);
  if (!ec) a.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("cannot listen on " + options_.host + ":" + std::to_string(options_.port) + ": " + ec.message());
  port_ = a.local_endpoint().port();
  acceptor_thread_ = std::thread([this] { acceptLoop(); });
}

void HttpServer::acceptLoop() {
  for (;;) {
    tcp::socket socket(impl_->io);
    beast::error_code ec;
    impl_->acceptor.accept(socket, ec);
    if (stopping_) return;
    if (ec) {
      if (ec == net::error::no_descriptors) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    const int fd = socket.release(ec);
    if (ec) continue;
    std::unique_lock<std::mutex> lock(mutex_);
    if (sessions_ >= options_.max_connections) {
      lock.unlock();
      static const char busy[] =
          "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: 75\r\n\r\n"
          "{\"error\":{\"message\":\"too many connections; try again\",\"details\":[]}}   \n";
      [[maybe_unused]] ssize_t n = ::send(fd, busy, sizeof busy - 1, MSG_NOSIGNAL);
      ::close(fd);
      continue;
    }
    ++sessions_;
    open_fds_.insert(fd);
    lock.unlock();
    std::thread([this, fd] {
      try {
        session(fd);
      } catch (const std::exception& e) {
        std::cerr << "herdlab: connection error: " << e.what() << "\n";
      }
      std::lock_guard<std::mutex> l(mutex_);
      open_fds_.erase(fd);
      ::close(fd);
      --sessions_;
      sessions_done_.notify_all();
    }).detach();
  }
}

void HttpServer::session(int fd) {
  // a connection thread may yield the CPU to the simulation workers (Linux: per thread)
  if (options_.connection_nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.connection_nice);
  // plain descriptors and poll(): every read and write has a deadline of its own, which
  // blocking socket calls cannot give
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  beast::flat_buffer buffer(options_.header_limit + 16384);

  auto send = [&](const std::string& bytes) {
    return sendAll(fd, bytes, Clock::now() + std::chrono::milliseconds(kWriteTimeoutMs));
  };
  auto sendError = [&](int status, const std::string& message) {
    const Response r = Api::error(status, message);
    http::response<http::string_body> res{static_cast<http::status>(status), 11};
    addHeaders(res, r);
    res.set(http::field::connection, "close");
    res.body() = r.body;
    res.prepare_payload();
    send(serialize(res));
    api_.metrics().count("invalid", status);
    // lingering close: take (and drop) what the client is still sending for a moment, so
    // that it reads this answer instead of a connection reset
    ::shutdown(fd, SHUT_WR);
    const auto until = Clock::now() + std::chrono::seconds(2);
    std::size_t drained = 0;
    char sink[16384];
    while (drained < 4 * options_.body_limit && msLeft(until) > 0) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, msLeft(until)) <= 0) break;
      const ssize_t n = ::recv(fd, sink, sizeof sink, MSG_DONTWAIT);
      if (n <= 0) break;
      drained += static_cast<std::size_t>(n);
    }
  };

  bool first = true;
  while (!stopping_) {
    // read one request; the whole of it must arrive before the deadline
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(options_.header_limit));
    parser.body_limit(options_.body_limit);
    const bool pending = buffer.size() > 0;
    const auto deadline = Clock::now() + std::chrono::milliseconds(first || pending ? options_.request_timeout_ms : options_.idle_timeout_ms);
    bool got_bytes = pending, timed_out = false, closed = false;
    beast::error_code ec;
    for (;;) {
      // feed what is buffered to the parser (a put() may stop after the header)
      while (buffer.size() > 0 && !parser.is_done()) {
        const std::size_t used = parser.put(buffer.data(), ec);
        buffer.consume(used);
        if (ec == http::error::need_more) ec = {};
        if (ec || used == 0) break;
      }
      if (ec || parser.is_done()) break;
      const int left = msLeft(deadline);
      if (left <= 0) {
        timed_out = true;
        break;
      }
      pollfd p{fd, POLLIN, 0};
      const int pr = ::poll(&p, 1, std::min(left, 1000));
      if (pr < 0 && errno != EINTR) {
        closed = true;
        break;
      }
      if (stopping_) return;
      if (pr <= 0) continue;
      if (buffer.size() >= buffer.max_size()) {
        ec = http::error::header_limit;
        break;
      }
      const std::size_t room = std::min<std::size_t>(16384, buffer.max_size() - buffer.size());
      auto space = buffer.prepare(room);
      const ssize_t n = ::recv(fd, space.data(), space.size(), MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
      if (n <= 0) {
        closed = true;
        break;
      }
      buffer.commit(static_cast<std::size_t>(n));
      got_bytes = true;
    }
    first = false;
    if (closed || (timed_out && !got_bytes)) return;  // the client closed, or stayed silent
    if (timed_out) return sendError(408, "the request did not arrive within " + std::to_string(options_.request_timeout_ms) + " ms");
    if (ec) {
      if (ec == http::error::body_limit) return sendError(413, "the request body exceeds 1 MiB");
      if (ec == http::error::header_limit || ec == http::error::buffer_overflow)
        return sendError(431, "the request headers exceed 16 KiB");
      return sendError(400, "malformed HTTP request: " + ec.message());
    }

    const http::request<http::string_body>& req = parser.get();
    Request request;
    request.method = std::string(req.method_string());
    request.target = std::string(req.target());
    for (const auto& f : req) {
      std::string name(f.name_string());
      std::transform(name.begin(), name.end(), name.begin(), ::tolower);
      request.headers[name] = std::string(f.value());
    }
    request.body = req.body();
    const bool keep_alive = req.keep_alive();
    const bool head = req.method() == http::verb::head;

    const auto handling = Clock::now();
    Response r = api_.handle(request);
    if (r.stream) {
      http::response<http::empty_body> res{static_cast<http::status>(r.status), req.version()};
      addHeaders(res, r);
      res.chunked(true);
      res.keep_alive(keep_alive);
      if (!send(serialize(res.base()))) return;
      SocketSink sink(fd, stopping_);
      if (!head) {
        try {
          r.stream(sink);
        } catch (const std::exception&) {
          return;  // the client went away mid-stream, or the stream failed: end it
        }
      }
      if (!sink.finish() || !keep_alive) return;
      continue;
    }
    http::response<http::string_body> res{static_cast<http::status>(r.status), req.version()};
    addHeaders(res, r);
    res.keep_alive(keep_alive);
    if (r.status != 204 && r.status != 304) {
      res.body() = std::move(r.body);
      res.prepare_payload();
    }
    const bool sent = head ? send(serialize(res.base())) : send(serialize(res));
    api_.metrics().observe(r.route, std::chrono::duration<double>(Clock::now() - handling).count());
    if (!sent || !keep_alive) return;
  }
}

void HttpServer::stop() {
  if (stopping_.exchange(true)) return;
  beast::error_code ec;
  if (impl_->acceptor.is_open()) ::shutdown(impl_->acceptor.native_handle(), SHUT_RDWR);
  if (acceptor_thread_.joinable()) acceptor_thread_.join();
  impl_->acceptor.close(ec);
  // wake every connection blocked in a read or write, then wait for its thread
  std::unique_lock<std::mutex> lock(mutex_);
  for (int fd : open_fds_) ::shutdown(fd, SHUT_RDWR);
  sessions_done_.wait_for(lock, std::chrono::seconds(3), [this] { return sessions_ == 0; });
}

}  // namespace herdlab::server
