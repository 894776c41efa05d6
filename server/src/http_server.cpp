#include "http_server.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <iostream>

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

void setTimeout(int fd, int option, int ms) {
  timeval tv{};
  ms = std::max(ms, 1);
  tv.tv_sec = ms / 1000;
  tv.tv_usec = (ms % 1000) * 1000;
  setsockopt(fd, SOL_SOCKET, option, &tv, sizeof tv);
}

// Writes a Response (headers and body, or a chunked stream) to the socket.
class SocketSink : public Sink {
 public:
  SocketSink(tcp::socket& s, const std::atomic<bool>& stopping) : socket_(s), stopping_(stopping) {}
  bool write(std::string_view data) override {
    if (failed_ || data.empty()) return !failed_;
    beast::error_code ec;
    net::write(socket_, http::make_chunk(net::buffer(data.data(), data.size())), ec);
    if (ec) failed_ = true;
    return !failed_;
  }
  bool stopping() const override { return stopping_.load(); }
  bool failed() const { return failed_; }

 private:
  tcp::socket& socket_;
  const std::atomic<bool>& stopping_;
  bool failed_ = false;
};

template <class Body>
void addHeaders(http::response<Body>& res, const Response& r) {
  res.set(http::field::server, "herdlab");
  if (!r.content_type.empty()) res.set(http::field::content_type, r.content_type);
  for (const auto& [k, v] : r.headers) res.set(k, v);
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
  net::io_context io;
  tcp::socket socket(io);
  beast::error_code ec;
  socket.assign(tcp::v4(), fd, ec);
  if (ec) socket.assign(tcp::v6(), fd, ec);
  if (ec) return;
  // the accept loop closes the descriptor (under its lock), not this socket
  struct Release {
    tcp::socket& s;
    ~Release() {
      beast::error_code e;
      if (s.is_open()) s.release(e);
    }
  } release{socket};
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  setTimeout(fd, SO_SNDTIMEO, 30000);
  beast::flat_buffer buffer(8192);

  auto sendError = [&](int status, const std::string& message) {
    const Response r = Api::error(status, message);
    http::response<http::string_body> res{static_cast<http::status>(status), 11};
    addHeaders(res, r);
    res.set(http::field::connection, "close");
    res.body() = r.body;
    res.prepare_payload();
    beast::error_code wec;
    http::write(socket, res, wec);
    api_.metrics().count("invalid", status);
  };

  bool first = true;
  while (!stopping_) {
    // read one request; the whole of it must arrive before the deadline
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(options_.header_limit));
    parser.body_limit(options_.body_limit);
    const auto started = Clock::now();
    const int budget = first || buffer.size() > 0 ? options_.request_timeout_ms : options_.idle_timeout_ms;
    bool got_bytes = buffer.size() > 0;
    ec = {};
    while (!parser.is_done()) {
      const int left = budget - static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - started).count());
      if (left <= 0) {
        ec = net::error::timed_out;
        break;
      }
      setTimeout(fd, SO_RCVTIMEO, left);
      const std::size_t before = buffer.size();
      http::read_some(socket, buffer, parser, ec);
      if (buffer.size() != before || parser.got_some()) got_bytes = true;
      if (ec) break;
    }
    first = false;
    if (ec) {
      if (ec == http::error::end_of_stream || ec == net::error::eof || ec == net::error::connection_reset || !got_bytes)
        return;  // the client closed, or stayed silent
      if (ec == http::error::body_limit) return sendError(413, "the request body exceeds 1 MiB");
      if (ec == http::error::header_limit) return sendError(431, "the request headers exceed 16 KiB");
      if (ec == net::error::timed_out || ec == net::error::would_block || ec == net::error::try_again)
        return sendError(408, "the request did not arrive within " + std::to_string(options_.request_timeout_ms / 1000) + " s");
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

    Response r = api_.handle(request);
    if (r.stream) {
      http::response<http::empty_body> res{static_cast<http::status>(r.status), req.version()};
      addHeaders(res, r);
      res.chunked(true);
      res.keep_alive(keep_alive);
      http::response_serializer<http::empty_body> sr{res};
      http::write_header(socket, sr, ec);
      if (ec) return;
      if (head) {
        net::write(socket, http::make_chunk_last(), ec);
        continue;
      }
      SocketSink sink(socket, stopping_);
      try {
        r.stream(sink);
      } catch (const std::exception&) {
        return;  // the client went away mid-stream, or the stream failed: end it
      }
      if (sink.failed()) return;
      net::write(socket, http::make_chunk_last(), ec);
      if (ec || !keep_alive) return;
      continue;
    }
    http::response<http::string_body> res{static_cast<http::status>(r.status), req.version()};
    addHeaders(res, r);
    res.keep_alive(keep_alive);
    if (r.status != 204 && r.status != 304) {
      res.body() = std::move(r.body);
      res.prepare_payload();
      if (head) res.body().clear();
    }
    if (head) {
      http::response_serializer<http::string_body> sr{res};
      http::write_header(socket, sr, ec);
    } else {
      http::write(socket, res, ec);
    }
    if (ec || !keep_alive) return;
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
