// HTTP/1.x framing without sockets: received bytes in, requests out (RequestReader); a
// response's head and the chunks of its body out (responseHead, chunk). The sessions of
// http_server.cpp only move these bytes; tests/fuzz/fuzz_http.cpp feeds raw bytes here.
#pragma once

#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/parser.hpp>
#include <boost/beast/http/string_body.hpp>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <string_view>

#include "message.h"

namespace herdlab::server {

struct HttpLimits {
  std::size_t request_line_limit = 8 * 1024;  // method, target and version: 414 beyond
  std::size_t header_limit = 16 * 1024;       // request line and header fields: 431 beyond
  std::size_t body_limit = 1024 * 1024;       // 1 MiB: 413 beyond
};

// Takes one request after another off the bytes of a connection. Framing it cannot trust
// is an error, after which the connection must close: a Transfer-Encoding other than
// exactly "chunked" (501; its body could be read as another request), Content-Length with
// Transfer-Encoding or twice (400), two Host fields (400), a version other than 1.0 and
// 1.1 (505), and the limits above.
class RequestReader {
 public:
  explicit RequestReader(HttpLimits limits = {});
  // How many more bytes it takes now (unparsed bytes are bounded by the header limit).
  std::size_t room() const;
  void append(std::string_view bytes);
  // Part of a request has arrived (the start of its deadline), or nothing is buffered.
  bool pending() const { return started_ || buffer_.size() > 0; }

  struct Result {
    enum class Kind { kNeedMore, kRequest, kError } kind = Kind::kNeedMore;
    Request request;          // kRequest
    bool keep_alive = false;  // kRequest: the client keeps the connection open
    int status = 0;           // kError: the answer (the connection closes after it)
    std::string message;      // kError
  };
  Result next();
  // The request waiting for its body asked `Expect: 100-continue`: true once, when the
  // interim "100 Continue" is to be sent.
  bool takeContinue() { return std::exchange(continue_, false); }

 private:
  Result error(int status, std::string message);
  std::optional<Result> checkHeader();
  HttpLimits limits_;
  boost::beast::flat_buffer buffer_;
  std::optional<boost::beast::http::request_parser<boost::beast::http::string_body>> parser_;
  bool started_ = false;         // the parser has taken bytes of the current request
  bool header_checked_ = false;  // checkHeader() ran for it
  bool continue_ = false;        // a 100 Continue is due (takeContinue)
};

// How a response's body travels (RFC 9112 6): Content-Length; chunked (HTTP/1.1
// streams); or until the connection closes (streams to HTTP/1.0 clients, which know no
// chunks).
enum class Framing { kLength, kChunked, kUntilClose };

struct ResponseHead {
  std::string bytes;  // status line and header fields, through the empty line
  Framing framing = Framing::kLength;
  bool keep_alive = false;  // the connection stays open after the body
  bool body = true;         // a body follows (not for HEAD, 204, 304)
};

// The head of `r` answering a request of HTTP `version` (10, 11); `head`: a HEAD
// request (the same fields as GET, and no body); `keep_alive`: whether the client would.
ResponseHead responseHead(const Response& r, int version, bool head, bool keep_alive);
// One chunk of a chunked body ("" gives nothing: an empty chunk would end the body).
std::string chunk(std::string_view data);
inline constexpr std::string_view kLastChunk = "0\r\n\r\n";

// The Content-Security-Policy of every answer. The dashboard's page: scripts, data and
// plots only from this server (no inline script, no eval), no plugins, never framed;
// inline styles are allowed because the plotting library sets them. Every other answer
// (JSON, CSV, the dashboard's files): nothing at all, and never framed.
inline const std::string kDashboardPolicy =
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";
inline const std::string kApiPolicy = "default-src 'none'; frame-ancestors 'none'; sandbox";

}  // namespace herdlab::server
