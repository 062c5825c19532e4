#pragma once
// Counters and latency histograms for GET /metrics (Prometheus text format
// 0.0.4). Thread-safe; labels are route patterns, never raw paths, so the
// number of series stays bounded.

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace kvp::server {

class Metrics {
 public:
  // One answered request; `millis` is wall time in the server.
  void request(const std::string& method, const std::string& route, int status, double millis);
  // One finished plan by status ("solved", "unsolvable", "limit", "cancelled", "error").
  void plan(const std::string& status, double millis);

  // The exposition text; `extra` (already formatted series) is appended.
  std::string text(const std::string& extra) const;

 private:
  static constexpr std::array<double, 12> kBuckets{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                   0.05,   0.1,   0.25,   0.5,   1.0,  5.0};  // seconds
  struct Histogram {
    std::array<std::int64_t, kBuckets.size()> counts{};  // not cumulative
    std::int64_t count = 0;
    double sum = 0;
    void add(double seconds);
  };
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, std::int64_t> requests_;  // (route, method, status)
  std::map<std::pair<std::string, std::string>, Histogram> latency_;            // (route, method)
  std::map<std::string, std::int64_t> plans_;
  Histogram plan_latency_;
};

}  // namespace kvp::server
