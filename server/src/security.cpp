#include "security.h"

#include <algorithm>
#include <boost/asio/ip/address.hpp>
#include <cctype>

#include "responses.h"

namespace herdlab::server {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string trim(const std::string& s) {
  const std::size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

bool isJsonType(const std::string& content_type) {
  const std::string type = trim(lower(content_type.substr(0, content_type.find(';'))));
  return type == "application/json" || (type.size() > 5 && type.compare(type.size() - 5, 5, "+json") == 0 &&
                                         type.rfind("application/", 0) == 0);
}
}  // namespace

bool splitAuthority(const std::string& authority, std::string& host, std::string& port) {
  const std::string a = lower(trim(authority));
  std::size_t host_end;
  if (!a.empty() && a.front() == '[') {
    host_end = a.find(']');
    if (host_end == std::string::npos) return false;
    host = a.substr(1, host_end - 1);
    ++host_end;
  } else {
    host_end = a.find(':');
    if (host_end == std::string::npos) host_end = a.size();
    host = a.substr(0, host_end);
  }
  port.clear();
  if (host_end < a.size()) {
    if (a[host_end] != ':') return false;
    port = a.substr(host_end + 1);
    if (port.empty() || port.size() > 5 || !std::all_of(port.begin(), port.end(), ::isdigit)) return false;
    if (std::stoi(port) > 65535) return false;  // five digits, but no port (127.0.0.1:99999)
  }
  if (!host.empty() && host.back() == '.') host.pop_back();
  // a registered name or an address: letters, digits, '-', '.', ':' (IPv6), '_'
  return !host.empty() && std::all_of(host.begin(), host.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '.' || c == ':' || c == '_';
  });
}

Guard::Guard(AccessPolicy policy) : policy_(std::move(policy)) {
  for (std::string& h : policy_.hosts) {
    std::string host, port;
    h = splitAuthority(h, host, port) ? host : lower(h);
  }
}

bool Guard::allowedHost(const std::string& host) const {
  if (host == "localhost") return true;
  if (std::find(policy_.hosts.begin(), policy_.hosts.end(), host) != policy_.hosts.end()) return true;
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(host, ec);
  if (ec) return false;
  return address.is_loopback() || policy_.any_ip;
}

std::optional<Response> Guard::checkHost(const Request& request, const std::optional<std::string>& authority) const {
  const bool has_host = request.has("host");
  if (!authority && !has_host) {
    if (request.version >= 11) return errorResponse(400, "an HTTP/1.1 request needs a Host header");
    return std::nullopt;  // HTTP/1.0 may leave it out; there is no name to check then
  }
  const std::string named = authority ? *authority : request.header("host");
  std::string host, port;
  if (!splitAuthority(named, host, port)) return errorResponse(400, "the Host header is not a host[:port]");
  if (!allowedHost(host)) {
    Response r = errorResponse(421, "this server does not answer to the name '" + host +
                                        "'; start it with --allow-host " + host + " if that name is meant to reach it");
    return r;
  }
  return std::nullopt;
}

std::optional<Response> Guard::checkChange(const Request& request, const std::optional<std::string>& authority) const {
  if (request.has("origin")) {
    // same origin: http:// and exactly the authority the request names (default port 80)
    const std::string origin = lower(trim(request.header("origin")));
    std::string ohost, oport, host, port;
    const bool same = origin.rfind("http://", 0) == 0 && splitAuthority(origin.substr(7), ohost, oport) &&
                      splitAuthority(authority ? *authority : request.header("host"), host, port) && ohost == host &&
                      (oport.empty() ? "80" : oport) == (port.empty() ? "80" : port);
    if (!same)
      return errorResponse(403, "a change from another web origin (" + origin +
                                    ") is refused: only this server's own pages may make changes");
  }
  if (!policy_.token.empty() && !bearerMatches(request.header("authorization"), policy_.token)) {
    Response r = errorResponse(401, "this server needs 'Authorization: Bearer TOKEN' for " + request.method + " requests");
    r.headers.emplace_back("WWW-Authenticate", "Bearer");
    return r;
  }
  if (!isJsonType(request.header("content-type")))
    return errorResponse(415, request.method + " requests need Content-Type: application/json (an empty body is fine "
                                               "where none is needed)");
  return std::nullopt;
}

bool Guard::bearerMatches(const std::string& authorization, const std::string& token) {
  const std::string value = trim(authorization);
  const std::size_t space = value.find_first_of(" \t");
  if (space == std::string::npos || lower(value.substr(0, space)) != "bearer") return false;
  const std::string given = trim(value.substr(space));
  // constant time in the token's length: no early exit on the first difference
  unsigned diff = given.size() == token.size() ? 0u : 1u;
  for (std::size_t i = 0; i < token.size(); ++i)
    diff |= static_cast<unsigned char>(i < given.size() ? given[i] : 0) ^ static_cast<unsigned char>(token[i]);
  return diff == 0;
}

}  // namespace herdlab::server
