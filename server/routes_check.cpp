#include "server/routes_check.h"

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/request_body.h"

namespace kvp::server {

using nlohmann::json;

Response CheckRoutes::check(const Request& req) {
  json body = parseBody(req);
  auto arg = [&](const char* key) { return kBodyReader.requiredString(body, key, ""); };
  std::string query = arg("query");
  std::vector<std::string> args;
  if (query == "reachable") {
    kBodyReader.checkFields(body, "", {"query", "location", "manipulator"});
    args = {arg("location"), arg("manipulator")};
  } else if (query == "hands_clear") {
    kBodyReader.checkFields(body, "", {"query", "moving", "to", "other", "other_at"});
    args = {arg("moving"), arg("to"), arg("other"), arg("other_at")};
  } else if (query == "in_view") {
    kBodyReader.checkFields(body, "", {"query", "target", "sensor"});
    args = {arg("target"), arg("sensor")};
  } else if (query == "swept_volume") {
    kBodyReader.checkFields(body, "", {"query", "manipulator", "location"});
    args = {arg("manipulator"), arg("location")};
  } else {
    kBodyReader.fail("query",
                     "unknown query '" + query + "' (expected reachable, hands_clear, in_view or swept_volume)");
  }
  auto state = scenes_.current();
  if (!state->session) throw HttpError(503, "unavailable", "the scene's session is not prepared");
  const Session& s = *state->session;
  json out{{"query", query}, {"scene_version", state->scene->version()}};
  if (query == "reachable") {
    ReachAnswer a = s.reachable(args[0], args[1]);
    out["reachable"] = a.reachable;
    if (!a.reason.empty()) out["reason"] = a.reason;
    json path = json::array();
    for (const auto& q : a.path) path.push_back(std::vector<double>(q.data(), q.data() + q.size()));
    out["path"] = path;
  } else if (query == "hands_clear") {
    out["clear"] = s.handsClear(args[0], args[1], args[2], args[3]);
  } else if (query == "in_view") {
    out["in_view"] = s.inView(args[0], args[1]);
  } else {
    geometry::ConvexSet set = s.sweptVolume(args[0], args[1]);
    json bodies = json::array();
    for (const auto& b : set.bodies) {
      json points = json::array();
      for (const auto& p : b.points()) points.push_back({p.x(), p.y(), p.z()});
      bodies.push_back({{"points", points}});
    }
    out["bodies"] = bodies;
  }
  return ok(out);
}

}  // namespace kvp::server
