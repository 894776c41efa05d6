#include "test_server.h"

#include <poll.h>
#include <utility>
#include <cerrno>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <gtest/gtest.h>
#include <iostream>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <regex>
#include <stdexcept>
#include <thread>

namespace herdlab::testing {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

HttpReply httpRequest(unsigned short port, const std::string& method, const std::string& target, const std::string& body,
                      const std::map<std::string, std::string>& headers) {
  // asynchronous operations on a beast::tcp_stream, so that every step has a deadline
  net::io_context io;
  beast::tcp_stream stream(io);
  http::request<http::string_body> req{http::string_to_verb(method), target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  req.prepare_payload();
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(1024 * 1024 * 1024);
  if (method == "HEAD") parser.skip(true);
  beast::error_code result;
  stream.expires_after(std::chrono::seconds(60));
  stream.async_connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port), [&](beast::error_code connected) {
    if (connected) {
      result = connected;
      return;
    }
    http::async_write(stream, req, [&](beast::error_code written, std::size_t) {
      if (written) {
        result = written;
        return;
      }
      http::async_read(stream, buffer, parser, [&](beast::error_code got, std::size_t) { result = got; });
    });
  });
  io.run();
  if (result) throw std::runtime_error("HTTP " + method + " " + target + ": " + result.message());
  HttpReply r;
  r.status = static_cast<int>(parser.get().result_int());
  for (const auto& f : parser.get()) {
    std::string name(f.name_string());
    for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    r.headers[name] = std::string(f.value());
  }
  r.body = parser.get().body();
  return r;
}

HttpReply httpPostJson(unsigned short port, const std::string& target, const std::string& json,
                       const std::map<std::string, std::string>& headers) {
  std::map<std::string, std::string> h = headers;
  h.emplace("Content-Type", "application/json");
  return httpRequest(port, "POST", target, json, h);
}

HttpReply httpChange(unsigned short port, const std::string& method, const std::string& target, const std::string& json,
                     const std::map<std::string, std::string>& headers) {
  std::map<std::string, std::string> h = headers;
  h.emplace("Content-Type", "application/json");
  return httpRequest(port, method, target, json, h);
}

RawConnection::RawConnection(unsigned short port, const std::string& address, int receive_buffer) {
  net::io_context io;
  tcp::socket socket(io);
  const auto a = net::ip::make_address(address);
  socket.open(a.is_v6() ? tcp::v6() : tcp::v4());
  if (receive_buffer > 0) socket.set_option(net::socket_base::receive_buffer_size(receive_buffer));
  socket.connect(tcp::endpoint(a, port));
  fd_ = socket.release();
}

void RawConnection::shutdownWrite() {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_WR);
}

RawConnection::~RawConnection() { close(); }

void RawConnection::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void RawConnection::send(const std::string& bytes) {
  std::string_view rest = bytes;
  while (!rest.empty()) {
    const ssize_t n = ::send(fd_, rest.data(), rest.size(), MSG_NOSIGNAL);
    if (n <= 0) return;  // the server closed: what it answered is still there to read
    rest.remove_prefix(static_cast<std::size_t>(n));
  }
}

const std::string& RawConnection::readUntil(const std::function<bool(const std::string&)>& done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (bool once = true; !closed_ && !(done && done(received_)); once = false) {
    // (at least one look, however short the timeout)
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
    if (left <= 0 && !once) break;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, std::max(left, 0)) <= 0) continue;
    char buf[16384];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      closed_ = true;
      reset_ = n < 0 && errno == ECONNRESET;
      break;
    }
    received_.append(buf, static_cast<std::size_t>(n));
  }
  return received_;
}

const std::string& RawConnection::readToClose(std::chrono::milliseconds timeout) { return readUntil({}, timeout); }

std::optional<ParsedReply> parseReply(const std::string& bytes, bool head) {
  http::response_parser<http::string_body> parser;
  parser.eager(true);
  parser.body_limit(1024 * 1024 * 1024);
  if (head) parser.skip(true);
  beast::error_code ec;
  std::size_t used = 0;
  while (used < bytes.size() && !parser.is_done()) {
    const std::size_t n = parser.put(net::buffer(bytes.data() + used, bytes.size() - used), ec);
    used += n;
    if (ec == http::error::need_more && n > 0) continue;
    if (ec || n == 0) break;
  }
  if (!parser.is_done()) {
    // a body that runs to the connection's end (HTTP/1.0 streams) ends with the bytes
    if (!parser.is_header_done() || parser.need_eof() == false) return std::nullopt;
    parser.put_eof(ec);
    if (ec) return std::nullopt;
  }
  ParsedReply out;
  out.size = used;
  out.reply.status = static_cast<int>(parser.get().result_int());
  for (const auto& f : parser.get()) {
    std::string name(f.name_string());
    for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out.reply.headers[name] = std::string(f.value());
  }
  out.reply.body = parser.get().body();
  return out;
}

bool waitFor(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (condition()) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::string rawExchange(unsigned short port, const std::string& bytes) {
  RawConnection c(port);
  c.send(bytes);
  return c.readToClose();
}

ServerProcess::ServerProcess(const std::string& db, const std::string& web, const std::vector<std::string>& extra,
                             const std::string& host, const std::vector<std::string>& env) {
  int err[2];
  if (pipe2(err, O_CLOEXEC) != 0) throw std::runtime_error("pipe");
  // its command line and environment are made before the fork: the child of a process with
  // other threads may call only what is async-signal-safe until it execs (a malloc there can
  // wait forever for a lock that a thread of the parent held at the fork)
  std::vector<std::string> args = {HERDLAB_BIN, "serve", "--host", host, "--port", "0", "--db", db, "--web", web};
  // its experiments at the lowest priority unless the test says otherwise: many a test keeps
  // one running for as long as it takes, and it takes only what the rest of the suite leaves
  if (std::find(extra.begin(), extra.end(), "--worker-nice") == extra.end()) args.insert(args.end(), {"--worker-nice", "19"});
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<std::string> vars = env;  // this environment, with `env` in place of what it names
  for (char** e = environ; *e; ++e) {
    const std::string var = *e;
    const std::string name = var.substr(0, var.find('='));
    if (std::none_of(env.begin(), env.end(), [&](const std::string& v) { return v.substr(0, v.find('=')) == name; }))
      vars.push_back(var);
  }
  std::vector<char*> argv, envp;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (auto& v : vars) envp.push_back(v.data());
  envp.push_back(nullptr);
  const pid_t test = getpid();
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork");
  if (pid_ == 0) {
    // it dies with the test, however the test ends (an abort skips ~ServerProcess): a server
    // left behind would keep ctest waiting on the output it shares, and the suite with it
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != test) _exit(127);
    // its stdout too goes to the log, not to the test's output (which ctest reads to its end)
    dup2(err[1], 1);
    dup2(err[1], 2);
    execve(argv[0], argv.data(), envp.data());
    _exit(127);
  }
  close(err[1]);
  err_fd_ = err[0];
  // a constructor that throws has no destructor: the server goes first
  const auto failed = [&](const std::string& what) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
    close(err_fd_);
    err_fd_ = -1;
    return std::runtime_error(what + log_);
  };
  // read stderr until the "serving on" line (at most 30 s)
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  const std::regex re("serving on http://(\\[[^\\]]*\\]|[^:/ ]+):(\\d+)[^\n]*\n");  // the whole line
  std::smatch m;
  while (!std::regex_search(log_, m, re)) {
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
    if (left <= 0) throw failed("herdlab serve did not start: ");
    pollfd p{err_fd_, POLLIN, 0};
    if (poll(&p, 1, left) <= 0) continue;
    char buf[1024];
    const ssize_t n = read(err_fd_, buf, sizeof buf);
    if (n <= 0) throw failed("herdlab serve exited: ");
    log_.append(buf, static_cast<std::size_t>(n));
  }
  port_ = static_cast<unsigned short>(std::stoi(m[2]));
}

void ServerProcess::drainLog() {
  // keep draining the log so the server never blocks on a full pipe
  pollfd p{err_fd_, POLLIN, 0};
  while (err_fd_ >= 0 && poll(&p, 1, 0) > 0) {
    char buf[1024];
    const ssize_t n = read(err_fd_, buf, sizeof buf);
    if (n <= 0) break;
    log_.append(buf, static_cast<std::size_t>(n));
  }
}

const std::string& ServerProcess::log() {
  drainLog();
  return log_;
}

int ServerProcess::stop(int sig, int seconds) {
  if (pid_ <= 0) return -1;
  kill(pid_, sig);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  for (;;) {
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    drainLog();
    if (r == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    if (std::chrono::steady_clock::now() > deadline) return -1;
    poll(nullptr, 0, 20);
  }
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0) stop(SIGKILL, 5);
  // a failed test shows what the server said (its last lines)
  if (::testing::Test::HasFailure() && !log_.empty())
    std::cerr << "herdlab serve's log" << (log_.size() > 8000 ? " (its end)" : "") << ":\n"
              << log_.substr(log_.size() > 8000 ? log_.size() - 8000 : 0) << "\n";
  if (err_fd_ >= 0) close(err_fd_);
}

}  // namespace herdlab::testing
