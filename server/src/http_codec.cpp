#include "http_codec.h"

#include <algorithm>
#include <boost/beast/http/error.hpp>
#include <boost/beast/http/status.hpp>
#include <cctype>
#include <cstdio>

namespace herdlab::server {

namespace beast = boost::beast;
namespace http = beast::http;

namespace {
std::string lowerTrimmed(std::string_view s) {
  const std::size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  std::string out = a == std::string_view::npos ? std::string() : std::string(s.substr(a, b - a + 1));
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

// "GET / HTTP/2.0" names a version we do not speak (505); "GET /a b HTTP/1.1" is just malformed
bool namesOtherVersion(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  const std::size_t space = line.rfind(' ');
  if (space == std::string_view::npos || std::count(line.begin(), line.end(), ' ') != 2) return false;
  const std::string_view v = line.substr(space + 1);
  return v.size() == 8 && v.substr(0, 5) == "HTTP/" && std::isdigit(static_cast<unsigned char>(v[5])) && v[6] == '.' &&
         std::isdigit(static_cast<unsigned char>(v[7])) && v != "HTTP/1.0" && v != "HTTP/1.1";
}
}  // namespace

RequestReader::RequestReader(HttpLimits limits) : limits_(limits), buffer_(limits.header_limit + 16 * 1024) {}

std::size_t RequestReader::room() const { return buffer_.max_size() - buffer_.size(); }

void RequestReader::append(std::string_view bytes) {
  const std::size_t n = std::min(bytes.size(), room());
  auto space = buffer_.prepare(n);
  std::copy_n(bytes.data(), n, static_cast<char*>(space.data()));
  buffer_.commit(n);
}

RequestReader::Result RequestReader::error(int status, std::string message) {
  Result r;
  r.kind = Result::Kind::kError;
  r.status = status;
  r.message = std::move(message);
  return r;
}

std::optional<RequestReader::Result> RequestReader::checkHeader() {
  const auto& m = parser_->get();
  if (m.version() != 10 && m.version() != 11) return error(505, "only HTTP/1.0 and HTTP/1.1 are spoken here");
  if (m.count(http::field::host) > 1)
    return error(400, "the request has more than one Host header");
  // Beast takes a repeated Content-Length of the same value; a proxy in front may have
  // framed it otherwise, so it is refused like differing ones
  const auto [cl_first, cl_last] = m.equal_range(http::field::content_length);
  if (std::distance(cl_first, cl_last) > 1 || (cl_first != cl_last && cl_first->value().find(',') != beast::string_view::npos))
    return error(400, "the request has more than one Content-Length");
  if (m.count(http::field::transfer_encoding) > 0) {
    std::string codings;
    const auto [first, last] = m.equal_range(http::field::transfer_encoding);
    for (auto it = first; it != last; ++it) codings += (codings.empty() ? "" : ",") + std::string(it->value());
    // the only coding taken is chunked, alone: anything else would leave the body's end
    // unknown, and its bytes could pass for another request
    if (lowerTrimmed(codings) != "chunked")
      return error(501, "Transfer-Encoding '" + codings + "' is not supported; only 'chunked' (alone) is");
  }
  // Expect (RFC 9110 10.1.1): 100-continue is answered with "100 Continue" before the body
  // is read (HTTP/1.1); any other expectation cannot be met
  if (auto expect = m.find(http::field::expect); expect != m.end()) {
    if (lowerTrimmed(std::string_view(expect->value().data(), expect->value().size())) != "100-continue")
      return error(417, "Expect '" + std::string(expect->value()) + "' cannot be met; only '100-continue' is understood");
    // (due only while none of the body has arrived: a client that sent it along waits for nothing)
    continue_ = m.version() == 11 && !parser_->is_done() && buffer_.size() == 0;
  }
  return std::nullopt;
}

RequestReader::Result RequestReader::next() {
  for (;;) {
    if (!parser_) {
      parser_.emplace();
      parser_->header_limit(static_cast<std::uint32_t>(limits_.header_limit));
      parser_->body_limit(limits_.body_limit);
      started_ = header_checked_ = continue_ = false;
    }
    if (parser_->is_done()) break;
    if (buffer_.size() == 0) return {};
    if (!started_) {
      // empty lines before a request line are ignored (RFC 9112 2.2): a client may send a
      // CRLF after a body
      const std::string_view ahead(static_cast<const char*>(buffer_.data().data()), buffer_.size());
      const std::size_t blank = std::min(ahead.find_first_not_of("\r\n"), ahead.size());
      buffer_.consume(blank);
      if (buffer_.size() == 0) return {};
    }
    const std::string_view data(static_cast<const char*>(buffer_.data().data()), buffer_.size());
    if (!started_) {
      // the request line alone (Beast would count a long one against the header limit)
      const std::size_t eol = data.find('\n');
      if ((eol == std::string_view::npos ? data.size() : eol) > limits_.request_line_limit)
        return error(414, "the request line is longer than " + std::to_string(limits_.request_line_limit / 1024) + " KiB");
    }
    beast::error_code ec;
    const std::size_t used = parser_->put(buffer_.data(), ec);
    if (ec && ec != http::error::need_more) {
      if (ec == http::error::body_limit) return error(413, "the request body exceeds 1 MiB");
      if (ec == http::error::header_limit) return error(431, "the request headers exceed 16 KiB");
      if (ec == http::error::bad_version && !started_ && namesOtherVersion(data.substr(0, data.find('\n'))))
        return error(505, "only HTTP/1.0 and HTTP/1.1 are spoken here");
      return error(400, "malformed HTTP request: " + ec.message());
    }
    buffer_.consume(used);
    if (used > 0) started_ = true;
    if (parser_->is_header_done() && !header_checked_) {
      header_checked_ = true;
      if (auto bad = checkHeader()) return *bad;
    }
    if (used == 0 && !parser_->is_done()) {
      if (room() == 0) return error(431, "the request headers exceed 16 KiB");
      return {};
    }
  }
  Result out;
  out.kind = Result::Kind::kRequest;
  http::request<http::string_body> m = parser_->release();
  parser_.reset();
  started_ = continue_ = false;
  Request& r = out.request;
  r.method = std::string(m.method_string());
  r.target = std::string(m.target());
  r.version = static_cast<int>(m.version());
  for (const auto& f : m) {
    std::string name(f.name_string());
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
    auto [it, fresh] = r.headers.emplace(name, std::string(f.value()));
    if (!fresh) it->second += ", " + std::string(f.value());  // RFC 9110 5.3
  }
  r.body = std::move(m.body());
  out.keep_alive = m.keep_alive();
  return out;
}

ResponseHead responseHead(const Response& r, int version, bool head, bool keep_alive) {
  ResponseHead h;
  const bool no_content = r.status < 200 || r.status == 204 || r.status == 304;
  h.framing = r.streamed() && !no_content ? (version >= 11 ? Framing::kChunked : Framing::kUntilClose) : Framing::kLength;
  h.keep_alive = keep_alive && h.framing != Framing::kUntilClose;
  h.body = !head && !no_content;
  std::string& o = h.bytes;
  const auto reason = http::obsolete_reason(static_cast<http::status>(r.status));
  o = (version >= 11 ? "HTTP/1.1 " : "HTTP/1.0 ") + std::to_string(r.status) + " " + std::string(reason) + "\r\n";
  auto field = [&](const std::string& name, const std::string& value) {
    std::string v = value;  // a value never ends the header early
    v.erase(std::remove_if(v.begin(), v.end(), [](char c) { return c == '\r' || c == '\n' || c == '\0'; }), v.end());
    o += name + ": " + v + "\r\n";
  };
  field("Server", "herdlab");
  if (!r.content_type.empty() && !no_content) field("Content-Type", r.content_type);
  // every answer: its type is the one it says (no sniffing), and no other site frames it
  // (a framed dashboard could be clicked through: clickjacking)
  field("X-Content-Type-Options", "nosniff");
  field("X-Frame-Options", "DENY");
  field("Content-Security-Policy", r.content_type.rfind("text/html", 0) == 0 ? kDashboardPolicy : kApiPolicy);
  for (const auto& [k, v] : r.headers) field(k, v);
  if (h.framing == Framing::kLength && !no_content) field("Content-Length", std::to_string(r.body.size()));
  if (h.framing == Framing::kChunked) field("Transfer-Encoding", "chunked");
  if (!h.keep_alive) field("Connection", "close");
  else if (version < 11) field("Connection", "keep-alive");
  o += "\r\n";
  return h;
}

std::string chunk(std::string_view data) {
  if (data.empty()) return {};
  char size[24];
  std::snprintf(size, sizeof size, "%zx\r\n", data.size());
  std::string out = size;
  out.append(data);
  out += "\r\n";
  return out;
}

}  // namespace herdlab::server
