#pragma once
// What an execution did: its state, the values it sensed and its
// timestamped trace (ExecutionResult, filled by Executor::run and read
// meanwhile through Executor::snapshot), and their JSON form (the trace
// format in README.md; kvp-server's execution resources).

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace kvp::execution {

struct TraceEntry {
  double t = 0.0;              // s since the execution started
  std::uint64_t stamp_ns = 0;  // system clock, ns since the Unix epoch
  std::string kind;            // "action", "move", "gripper", "sensed", "replan", "stop", "failure", "done", ...
  int node = -1;
  std::string text;  // action call, fluent, reason
  std::string robot, command_id;
  std::string value, source;  // sensed: value and where it came from (injected, detection, sense request)
  double duration = 0.0;      // s: move duration as commanded, or time waited
};

enum class ExecutionState { kPending, kRunning, kSucceeded, kFailed, kCancelled };
const char* toString(ExecutionState state);

struct ExecutionResult {
  ExecutionState state = ExecutionState::kPending;
  std::string reason;  // why it failed or was cancelled
  int replans = 0;
  int leaf = -1;                              // the done node reached
  std::map<std::string, std::string> sensed;  // fluent -> value
  std::vector<TraceEntry> trace;
  double duration = 0.0;  // s
  // The actions' time, arms at once (docs/schedule.md): from the first
  // action's start to the last one's end, and the sum of their durations
  // (what one action at a time would take).
  double makespan = 0.0, sequential_duration = 0.0;  // s
};

// {"state", "reason", "current_node", "leaf", "replans", "duration", "makespan",
//  "sequential_duration", "sensed": {...}, "trace": [...]}
nlohmann::ordered_json toJson(const ExecutionResult& result, int current_node = -1);

}  // namespace kvp::execution
