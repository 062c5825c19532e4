#include "server/routes_events.h"

#include <chrono>
#include <memory>
#include <thread>

namespace kvp::server {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::chrono::milliseconds kPoll{100};
constexpr std::chrono::seconds kKeepAlive{10};

std::string event(const char* name, const nlohmann::ordered_json& data) {
  return std::string("event: ") + name + "\ndata: " + data.dump() + "\n\n";
}

// A source's value, or null when it throws (nothing to say now).
nlohmann::ordered_json sample(const std::function<nlohmann::ordered_json()>& source) {
  if (!source) return nullptr;
  try {
    return source();
  } catch (...) {
    return nullptr;
  }
}

}  // namespace

Response EventRoutes::events(const Request&) {
  if (streams_.fetch_add(1) >= kMaxStreams) {
    --streams_;
    throw HttpError(429, "too_many_requests",
                    "already " + std::to_string(kMaxStreams) + " event streams open: close one first");
  }
  Response r;
  r.content_type = "text/event-stream";
  r.headers["Cache-Control"] = "no-cache";
  r.headers["X-Accel-Buffering"] = "no";  // nginx: pass events on as they come
  // The stream's place is given back when the last copy of the response
  // goes, whether or not the stream ever ran (a client gone before it).
  std::shared_ptr<void> slot(nullptr, [this](void*) { --streams_; });
  r.stream = [this, slot](const Response::Send& send) {
    if (!send("retry: 1000\n\n")) return;
    std::string last_robots, last_execution, last_plan, last_arms;
    int polls = 0;
    Clock::time_point quiet_since = Clock::now();
    while (!stopping_.load()) {
      bool said = false;
      const auto say = [&](const char* name, const nlohmann::ordered_json& data, std::string& last) {
        if (data.is_null()) {
          last.clear();  // nothing now: the same value later is news again
          return true;
        }
        std::string text = data.dump();
        if (text == last) return true;
        last = std::move(text);
        said = true;
        return send(event(name, data));
      };
      if (!say("robots", sample(sources_.robots), last_robots)) return;
      if (!say("execution", sample(sources_.execution), last_execution)) return;
      if (!say("plan", sample(sources_.plan), last_plan)) return;
      if (polls++ % 2 == 0 && !say("arms", sample(sources_.arms), last_arms)) return;
      if (said) {
        quiet_since = Clock::now();
      } else if (Clock::now() - quiet_since > kKeepAlive) {
        if (!send(": keep-alive\n\n")) return;
        quiet_since = Clock::now();
      }
      std::this_thread::sleep_for(kPoll);
    }
  };
  return r;
}

}  // namespace kvp::server
