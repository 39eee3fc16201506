// Request metrics in the Prometheus text exposition format (version 0.0.4): requests by
// route and status, a latency histogram per route, bytes sent; cache figures are appended
// by the caller. Thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace pdeface::server {

class Metrics {
 public:
  // Latency bucket upper bounds, seconds.
  static constexpr std::array<double, 12> kBuckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                      0.05,   0.1,   0.25,   0.5,   1.0,  2.5};

  // `route` is the route pattern ("/v1/models/{id}"), never the raw path (bounded labels).
  void record(const std::string& route, int status, double seconds, uint64_t body_bytes);
  // A reply cut short before its last byte ("slow_reader", "write_timeout", "client_closed").
  void record_abort(const std::string& reason);

  // The pdeface_http_* families.
  std::string prometheus_text() const;

 private:
  struct Histogram {
    std::array<uint64_t, kBuckets.size()> counts{};
    uint64_t count = 0;
    double sum = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  std::map<std::string, uint64_t> bytes_;
  std::map<std::string, uint64_t> aborted_;
};

}  // namespace pdeface::server
