// An execution's result at the edge: toString(ExecutionState) and toJson (result.h).

#include "execution/result.h"

#include <nlohmann/json.hpp>

namespace kvp::execution {

const char* toString(ExecutionState state) {
  switch (state) {
    case ExecutionState::kPending: return "pending";
    case ExecutionState::kRunning: return "running";
    case ExecutionState::kSucceeded: return "succeeded";
    case ExecutionState::kFailed: return "failed";
    case ExecutionState::kCancelled: return "cancelled";
  }
  return "?";
}

nlohmann::ordered_json toJson(const ExecutionResult& r, int current_node) {
  nlohmann::ordered_json j;
  j["state"] = toString(r.state);
  j["reason"] = r.reason;
  j["current_node"] = current_node;
  j["leaf"] = r.leaf;
  j["replans"] = r.replans;
  j["duration"] = r.duration;
  j["makespan"] = r.makespan;
  j["sequential_duration"] = r.sequential_duration;
  j["sensed"] = nlohmann::ordered_json::object();
  for (const auto& [f, v] : r.sensed) j["sensed"][f] = v;
  j["trace"] = nlohmann::ordered_json::array();
  for (const TraceEntry& e : r.trace) {
    nlohmann::ordered_json t;
    t["t"] = e.t;
    t["stamp_ns"] = e.stamp_ns;
    t["kind"] = e.kind;
    if (e.node >= 0) t["node"] = e.node;
    if (!e.text.empty()) t["text"] = e.text;
    if (!e.robot.empty()) t["robot"] = e.robot;
    if (!e.command_id.empty()) t["command_id"] = e.command_id;
    if (!e.value.empty()) t["value"] = e.value;
    if (!e.source.empty()) t["source"] = e.source;
    if (e.duration > 0.0) t["duration"] = e.duration;
    j["trace"].push_back(std::move(t));
  }
  return j;
}

}  // namespace kvp::execution
