#include "server/metrics.h"

#include <cstdio>

namespace pdeface::server {

void Metrics::record(const std::string& route, int status, double seconds, uint64_t body_bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++requests_[{route, status}];
  Histogram& h = latency_[route];
  for (size_t i = 0; i < kBuckets.size(); ++i) {
    if (seconds <= kBuckets[i]) ++h.counts[i];
  }
  ++h.count;
  h.sum += seconds;
  bytes_[route] += body_bytes;
}

void Metrics::record_abort(const std::string& reason) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++aborted_[reason];
}

std::string Metrics::prometheus_text() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::string out;
  char buf[256];
  out += "# HELP pdeface_http_requests_total HTTP requests by route and status.\n";
  out += "# TYPE pdeface_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    std::snprintf(buf, sizeof buf, "pdeface_http_requests_total{route=\"%s\",status=\"%d\"} %llu\n", key.first.c_str(),
                  key.second, static_cast<unsigned long long>(n));
    out += buf;
  }
  out += "# HELP pdeface_http_request_duration_seconds Time from request headers read to reply written.\n";
  out += "# TYPE pdeface_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    for (size_t i = 0; i < kBuckets.size(); ++i) {
      std::snprintf(buf, sizeof buf, "pdeface_http_request_duration_seconds_bucket{route=\"%s\",le=\"%g\"} %llu\n",
                    route.c_str(), kBuckets[i], static_cast<unsigned long long>(h.counts[i]));
      out += buf;
    }
    std::snprintf(buf, sizeof buf, "pdeface_http_request_duration_seconds_bucket{route=\"%s\",le=\"+Inf\"} %llu\n",
                  route.c_str(), static_cast<unsigned long long>(h.count));
    out += buf;
    std::snprintf(buf, sizeof buf, "pdeface_http_request_duration_seconds_sum{route=\"%s\"} %.9f\n", route.c_str(), h.sum);
    out += buf;
    std::snprintf(buf, sizeof buf, "pdeface_http_request_duration_seconds_count{route=\"%s\"} %llu\n", route.c_str(),
                  static_cast<unsigned long long>(h.count));
    out += buf;
  }
  out += "# HELP pdeface_http_response_body_bytes_total Bytes of response bodies sent, by route.\n";
  out += "# TYPE pdeface_http_response_body_bytes_total counter\n";
  for (const auto& [route, n] : bytes_) {
    std::snprintf(buf, sizeof buf, "pdeface_http_response_body_bytes_total{route=\"%s\"} %llu\n", route.c_str(),
                  static_cast<unsigned long long>(n));
    out += buf;
  }
  out += "# HELP pdeface_http_replies_aborted_total Replies cut short before their last byte, by reason.\n";
  out += "# TYPE pdeface_http_replies_aborted_total counter\n";
  for (const char* reason : {"slow_reader", "write_timeout", "client_closed"}) {
    const auto it = aborted_.find(reason);
    std::snprintf(buf, sizeof buf, "pdeface_http_replies_aborted_total{reason=\"%s\"} %llu\n", reason,
                  static_cast<unsigned long long>(it == aborted_.end() ? 0 : it->second));
    out += buf;
  }
  return out;
}

}  // namespace pdeface::server
