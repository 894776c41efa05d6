// What the HTTP layer and the API exchange: a parsed request, a response, and the Sink a
// streamed response writes to. Nothing here knows sockets (Beast's http_server_async
// pattern: Api::handle is a pure function of the request; sessions only move bytes).
#pragma once

#include <functional>
#include <memory>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace herdlab::server {

struct Request {
  std::string method;  // "GET", "POST", ...
  std::string target;  // as sent: origin form "/path?query", or absolute form "http://host/path?query"
  int version = 11;    // 10 or 11 (HTTP/1.0, HTTP/1.1)
  std::map<std::string, std::string> headers;  // names in lower case; repeated fields joined with ", "
  std::string body;
  // True once nobody waits for the answer any more (the client has gone, or the server is
  // stopping): a handler that runs long (POST /trials) gives up. Empty: never.
  std::function<bool()> abandoned;

  std::string header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? std::string() : it->second;
  }
  bool has(const std::string& lower_name) const { return headers.count(lower_name) > 0; }
};

// Where a streaming response writes; write() is false once the client has gone.
class Sink {
 public:
  virtual ~Sink() = default;
  virtual bool write(std::string_view data) = 0;
  virtual bool stopping() const = 0;  // the server is shutting down: end the stream now
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // set for streamed bodies: called once the headers are sent (chunked for HTTP/1.1,
  // up to the closed connection for HTTP/1.0)
  std::function<void(Sink&)> stream;
  std::string route;  // the matched route pattern, for metrics ("/experiments/{id}")
  // what the answer keeps until it has been sent (a trial request's slot)
  std::shared_ptr<void> hold;
};

}  // namespace herdlab::server
