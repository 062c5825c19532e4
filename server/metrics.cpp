#include "server/metrics.h"

#include <sstream>
#include <tuple>

namespace kvp::server {

namespace {

// Label values escape backslash, quote and newline.
std::string label(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

void Metrics::Histogram::add(double seconds) {
  for (std::size_t i = 0; i < kBuckets.size(); ++i) {
    if (seconds <= kBuckets[i]) {
      ++counts[i];
      break;
    }
  }
  ++count;
  sum += seconds;
}

void Metrics::request(const std::string& method, const std::string& route, int status, double millis) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++requests_[{route, method, status}];
  latency_[{route, method}].add(millis / 1000.0);
}

void Metrics::plan(const std::string& status, double millis) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++plans_[status];
  plan_latency_.add(millis / 1000.0);
}

std::string Metrics::text(const std::string& extra) const {
  std::ostringstream o;
  o.precision(9);
  auto histogram = [&o](const std::string& name, const std::string& labels, const Histogram& h) {
    std::int64_t cumulative = 0;
    std::string sep = labels.empty() ? "" : ",";
    for (std::size_t i = 0; i < kBuckets.size(); ++i) {
      cumulative += h.counts[i];
      o << name << "_bucket{" << labels << sep << "le=\"" << kBuckets[i] << "\"} " << cumulative << "\n";
    }
    o << name << "_bucket{" << labels << sep << "le=\"+Inf\"} " << h.count << "\n";
    std::string braces = labels.empty() ? "" : "{" + labels + "}";
    o << name << "_sum" << braces << " " << h.sum << "\n";
    o << name << "_count" << braces << " " << h.count << "\n";
  };
  std::lock_guard<std::mutex> lock(mutex_);
  o << "# HELP kvp_http_requests_total HTTP requests answered, by route pattern, method and status.\n"
    << "# TYPE kvp_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [route, method, status] = key;
    o << "kvp_http_requests_total{route=\"" << label(route) << "\",method=\"" << method << "\",status=\"" << status
      << "\"} " << n << "\n";
  }
  o << "# HELP kvp_http_request_duration_seconds Time from request read to response ready.\n"
    << "# TYPE kvp_http_request_duration_seconds histogram\n";
  for (const auto& [key, h] : latency_) {
    histogram("kvp_http_request_duration_seconds", "route=\"" + label(key.first) + "\",method=\"" + key.second + "\"",
              h);
  }
  o << "# HELP kvp_plans_total Plans finished, by status.\n# TYPE kvp_plans_total counter\n";
  for (const auto& [status, n] : plans_) o << "kvp_plans_total{status=\"" << label(status) << "\"} " << n << "\n";
  o << "# HELP kvp_plan_duration_seconds Time from a plan's start on a worker to its result.\n"
    << "# TYPE kvp_plan_duration_seconds histogram\n";
  histogram("kvp_plan_duration_seconds", "", plan_latency_);
  o << extra;
  return o.str();
}

}  // namespace kvp::server
