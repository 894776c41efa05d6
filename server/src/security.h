// Who may talk to the API, and who may change things (docs/security.md):
//  - Host: every request must name this server: localhost, a loopback address, the
//    address it listens on, or a name given with --allow-host, else 421. A DNS-rebinding
//    page reaches 127.0.0.1 under its own name, and is refused here. Bound to a wildcard
//    address (0.0.0.0, ::), any IP literal names this machine.
//  - Origin: a change (POST, PATCH, DELETE) that carries Origin (every browser's does) must come
//    from this very server (the origin of the Host it names), else 403: another page the
//    researcher has open cannot submit, cancel or delete anything.
//  - Content-Type: a change must be application/json (an empty body is fine for cancel,
//    resume and delete), else 415: an HTML form cannot send that, and a script on another
//    origin needs a CORS preflight for it, which this server never grants.
//  - Authorization: with a token, a change needs "Bearer TOKEN" (the scheme in any case).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "message.h"

namespace herdlab::server {

struct AccessPolicy {
  std::string token;               // empty: changes need no token
  std::vector<std::string> hosts;  // names a Host may carry, besides localhost and loopback addresses
  bool any_ip = false;             // listening on a wildcard address
};

class Guard {
 public:
  explicit Guard(AccessPolicy policy);
  // The Host (or an absolute target's authority) of a request: nullopt if it names this
  // server, else the refusal (400 for HTTP/1.1 without Host, 421 for another name).
  std::optional<Response> checkHost(const Request& request, const std::optional<std::string>& authority) const;
  // A change (any method but GET and HEAD): its Origin, token and Content-Type (403, 401, 415).
  std::optional<Response> checkChange(const Request& request, const std::optional<std::string>& authority) const;
  // "Bearer TOKEN", the scheme in any case (RFC 7235), the token compared in constant time.
  static bool bearerMatches(const std::string& authorization, const std::string& token);

 private:
  bool allowedHost(const std::string& host) const;
  AccessPolicy policy_;
};

// An authority "host[:port]" ("[v6]:port" for IPv6) split and normalised: host in lower
// case without brackets or a trailing dot, the port ("" if none). False if malformed.
bool splitAuthority(const std::string& authority, std::string& host, std::string& port);

}  // namespace herdlab::server
