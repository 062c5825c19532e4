#pragma once
// GET /v1/events: what changes, pushed to the client as Server-Sent Events
// (text/event-stream) on the API's own port, for the viewer (/ui) and any
// other watcher:
//   event: robots     {"robots": [...]} as GET /v1/robots, at most 10 a second
//   event: execution  the running (else the latest) execution: its id, plan
//                     id, state, reason, current node, leaf, replans,
//                     sensed values and trace length, whenever that changes
//   event: plan       {"plan_id", "state", "status"} of the newest plan, when
//                     it changes
//   event: arms       {"arms": [{"name", "hulls"}]}: the arms' links where the
//                     live joint states have them, when they move (at most 5
//                     a second)
// each `data:` one JSON line. Without DDS there are no robots or executions
// (`robots` says {"robots": [], "dds": false} once). A comment line every 10
// s keeps proxies from closing an idle stream. At most kMaxStreams streams
// at once (429 beyond: each holds an HTTP thread).

#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>

#include "server/http.h"

namespace kvp::server {

// Where the events come from; each returns null JSON for nothing (yet).
struct EventSources {
  std::function<nlohmann::ordered_json()> robots;
  std::function<nlohmann::ordered_json()> execution;
  std::function<nlohmann::ordered_json()> plan;
  std::function<nlohmann::ordered_json()> arms;
};

class EventRoutes {
 public:
  static constexpr int kMaxStreams = 16;

  explicit EventRoutes(EventSources sources) : sources_(std::move(sources)) {}
  ~EventRoutes() { stop(); }

  Response events(const Request& request);  // GET /v1/events
  // Ends every stream within a poll period (the server is stopping).
  void stop() { stopping_.store(true); }

 private:
  EventSources sources_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> streams_{0};
};

}  // namespace kvp::server
