#pragma once
// The geometric checks of kvp-server (api/openapi.yaml, docs/service.md):
//   POST /v1/check {query: reachable | hands_clear | in_view | swept_volume, ...}
// answered by the current scene's kvp::Session (its extern library), with
// the scene version the answer is about.

#include "server/http.h"
#include "server/scene_store.h"

namespace kvp::server {

class CheckRoutes {
 public:
  explicit CheckRoutes(const SceneStore& scenes) : scenes_(scenes) {}

  Response check(const Request& request);

 private:
  const SceneStore& scenes_;
};

}  // namespace kvp::server
