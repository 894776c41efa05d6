// What /metrics says of the HTTP side: requests by route and status code, and the
// server's own time per request (from the request read to the response sent) as a
// histogram by route. Called from every connection thread.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace herdlab::server {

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
  mutable std::mutex mutex_;                            // guards counts_ and durations_
  std::map<std::pair<std::string, int>, long> counts_;  // (route, status) -> requests
  std::map<std::string, Histogram> durations_;
};

}  // namespace herdlab::server
