// What the HTTP layer and the API exchange: a parsed request, a response, and the Sink a
// streamed response writes to. Nothing here knows sockets (Beast's http_server_async
// pattern: Api::handle is a pure function of the request; sessions only move bytes).
#pragma once

#include <functional>
#include <memory>
#include <map>
#include <mutex>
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

// An answer without end that waits for news instead of a thread (an event stream). The
// transport sends what next() returns: at once, whenever wake() is called (from any
// thread), and once a second; next() runs on a thread that may wait briefly (it may read
// the database), never two at once for one feed.
class Feed {
 public:
  virtual ~Feed() = default;
  // What to send now ("" for nothing); `ended` set once the stream is over. `stopping`:
  // the server stops, so end now.
  virtual std::string next(bool stopping, bool& ended) = 0;
  // The transport's: how wake() reaches it.
  void onWake(std::function<void()> wake) {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    wake_ = std::move(wake);
  }

 protected:
  // There is news: next() has something to send.
  void wake() {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    if (wake_) wake_();
  }

 private:
  std::mutex wake_mutex_;
  std::function<void()> wake_;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // set for streamed bodies: called once the headers are sent (chunked for HTTP/1.1,
  // up to the closed connection for HTTP/1.0)
  std::function<void(Sink&)> stream;
  // or an event stream (chunked in the same way)
  std::shared_ptr<Feed> feed;
  bool streamed() const { return stream || feed; }
  std::string route;  // the matched route pattern, for metrics ("/experiments/{id}")
  // what the answer keeps until it has been sent (a trial request's slot)
  std::shared_ptr<void> hold;
};

}  // namespace herdlab::server
