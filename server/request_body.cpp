#include "server/request_body.h"

namespace kvp::server {

using nlohmann::json;

json parseBody(const Request& request) {
  json j = parseJson(request.body, "(body)");
  kBodyReader.object(j, "");
  return j;
}

Response ok(const json& body, int status) { return Response::json(status, body.dump()); }

void rethrowAt(const Error& e, const std::string& prefix) {
  Location w = e.where();
  w.file.clear();
  w.path = w.path.empty() ? prefix : jsonPath(prefix, w.path);
  throw Error(e.code(), e.message(), w);
}

}  // namespace kvp::server
