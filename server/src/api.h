// The REST API as a pure handler: a parsed request in, a response out (Beast's
// handle_request pattern). Sessions in http_server.cpp only move bytes. Nothing here
// knows sockets; streaming responses (CSV, Server-Sent Events) write through a Sink.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "herdlab/jobs/pool.h"
#include "herdlab/jobs/storage.h"

namespace herdlab::server {

struct Request {
  std::string method;  // "GET", "POST", ...
  std::string target;  // path and query, as sent
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;
  std::string header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// Where a streaming response writes; write() is false once the client has gone.
class Sink {
 public:
  virtual ~Sink() = default;
  virtual bool write(std::string_view data) = 0;
  virtual bool stopping() const = 0;  // the server is shutting down
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // set for streamed bodies (chunked): called once the headers are sent
  std::function<void(Sink&)> stream;
  std::string route;  // the matched route pattern, for metrics ("/experiments/{id}")
};

struct Route {
  std::string method;
  std::string pattern;  // OpenAPI style: /experiments/{id}
};

struct ApiOptions {
  std::string token;    // empty: no authentication
  std::string web_dir;  // static files; empty: none
  int workers = 2;
};

// Requests by route and status code, and the server's own time per request (from the
// request read to the response sent) as a histogram by route, for /metrics.
class HttpMetrics {
 public:
  void count(const std::string& route, int status);
  void observe(const std::string& route, double seconds);
  std::string prometheus() const;
  static const std::vector<double>& buckets();  // upper bounds in seconds

 private:
  struct Histogram {
    std::vector<long> counts;  // per bucket, not cumulative; the last is +Inf
    double sum = 0;
    long n = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, long> counts_;
  std::map<std::string, Histogram> durations_;
};

class Api {
 public:
  Api(jobs::Storage& storage, jobs::Pool& pool, ApiOptions options);
  Response handle(const Request& request);
  // Every API route (the static files under / are not listed).
  static const std::vector<Route>& routes();
  HttpMetrics& metrics() { return metrics_; }
  // A JSON error response: {"error": {"message", "details": [{"pointer", "problem"}]}}.
  static Response error(int status, const std::string& message, const jobs::Problems& details = {});

 private:
  Response dispatch(const Request& request, const std::string& path, const std::map<std::string, std::string>& query);
  Response health();
  Response metricsText();
  Response openapi();
  Response presets();
  Response listExperiments(const std::map<std::string, std::string>& query);
  Response createExperiment(const Request& request, const std::map<std::string, std::string>& query);
  Response getExperiment(long id);
  Response deleteExperiment(long id);
  Response cancelExperiment(long id);
  Response results(long id, const std::map<std::string, std::string>& query);
  Response csv(long id, const std::string& which);
  Response events(long id);
  Response listControllers();
  Response getController(const std::string& name);
  Response createController(const Request& request);
  Response trial(const Request& request);
  Response staticFile(const std::string& path);

  jobs::Storage& storage_;
  jobs::Pool& pool_;
  ApiOptions options_;
  HttpMetrics metrics_;
  std::chrono::steady_clock::time_point started_;
};

// Percent-decodes a path or query component; false on a malformed escape or a NUL.
bool percentDecode(std::string_view in, std::string& out, bool plus_is_space);

}  // namespace herdlab::server
