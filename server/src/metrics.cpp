#include "metrics.h"

#include <algorithm>
#include <sstream>

namespace herdlab::server {

void HttpMetrics::count(const std::string& route, int status) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++counts_[{route, status}];
}

const std::vector<double>& HttpMetrics::buckets() {
  static const std::vector<double> b = {0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1, 5};
  return b;
}

void HttpMetrics::observe(const std::string& route, double seconds) {
  const auto& b = buckets();
  const std::size_t i = static_cast<std::size_t>(std::lower_bound(b.begin(), b.end(), seconds) - b.begin());
  std::lock_guard<std::mutex> lock(mutex_);
  Histogram& h = durations_[route];
  if (h.counts.empty()) h.counts.assign(b.size() + 1, 0);
  ++h.counts[i];
  h.sum += seconds;
  ++h.n;
}

std::string HttpMetrics::prometheus() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::ostringstream o;
  o << "# HELP herdlab_http_request_duration_seconds Server time per request, from the request read to the response sent.\n"
       "# TYPE herdlab_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : durations_) {
    long cumulative = 0;
    for (std::size_t i = 0; i < buckets().size(); ++i) {
      cumulative += h.counts[i];
      o << "herdlab_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"" << buckets()[i] << "\"} " << cumulative << "\n";
    }
    o << "herdlab_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << h.n << "\n";
    o << "herdlab_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum << "\n";
    o << "herdlab_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.n << "\n";
  }
  o << "# HELP herdlab_http_requests_total HTTP requests by route and status code.\n"
       "# TYPE herdlab_http_requests_total counter\n";
  for (const auto& [key, n] : counts_)
    o << "herdlab_http_requests_total{route=\"" << key.first << "\",code=\"" << key.second << "\"} " << n << "\n";
  return o.str();
}

}  // namespace herdlab::server
