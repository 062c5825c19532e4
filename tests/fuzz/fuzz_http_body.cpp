// The request bodies of kvp-server's routes, handed to the route handlers
// of a real Service (no socket: what HttpServer does after reading a
// request). The input is "METHOD /v1/route\n" and the body; the routes
// with a body are tried (POST /v1/plan, PUT /v1/scene, POST
// /v1/scene/objects, PATCH /v1/scene/objects/{id}, POST /v1/check). An
// answer of 500 or an exception that is not an HttpError or kvp::Error is a
// finding: the server would have answered "internal error".
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "core/log.h"
#include "fuzz_target.h"
#include "server/service.h"

namespace {

kvp::server::Service& service() {
  static std::unique_ptr<kvp::server::Service> s = [] {
    kvp::server::Config c;
    c.store = "memory";
    c.model_roots = {KVP_SOURCE_DIR "/models"};
    c.timeout_ms = 20;  // a body that is a real plan request plans briefly
    c.max_timeout_ms = 20;
    c.max_nodes = 2000;
    c.plan_threads = 1;
    c.log_level = "off";
    kvp::configureLogging(kvp::LogFormat::kText, "off");
    return std::make_unique<kvp::server::Service>(c);
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text = kvp::fuzz::asText(data, size);
  auto newline = text.find('\n');
  if (newline == std::string_view::npos) return 0;
  std::string_view line = text.substr(0, newline);
  auto space = line.find(' ');
  if (space == std::string_view::npos) return 0;
  kvp::server::Request req;
  req.method = std::string(line.substr(0, space));
  req.path = std::string(line.substr(space + 1));
  req.body = std::string(text.substr(newline + 1));
  req.header = [](const std::string&) { return std::string(); };
  static const std::vector<kvp::server::Route> routes = service().routes();
  for (const auto& r : routes) {
    std::string pattern = r.pattern;
    auto brace = pattern.find('{');
    if (brace != std::string::npos) {
      // One parameter at the end ("/v1/scene/objects/{id}"): take the rest of the path.
      if (req.path.compare(0, brace, pattern, 0, brace) != 0) continue;
      std::string name = pattern.substr(brace + 1, pattern.find('}') - brace - 1);
      req.params[name] = req.path.substr(brace);
    } else if (pattern != req.path) {
      continue;
    }
    if (r.method != req.method) continue;
    try {
      kvp::server::Response res = r.handler(req);
      if (res.status >= 500 && res.status != 503) {
        std::fprintf(stderr, "%s %s answered %d: %s\n", req.method.c_str(), req.path.c_str(), res.status,
                     res.body.c_str());
        std::abort();
      }
    } catch (const kvp::server::HttpError& e) {
      if (e.status() >= 500 && e.status() != 503) std::abort();
    } catch (const kvp::Error& e) {
      if (e.code() == kvp::ErrorCode::kInternal) {
        std::fprintf(stderr, "internal error: %s\n", e.what());
        std::abort();
      }
    }
    break;
  }
  return 0;
}
