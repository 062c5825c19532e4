#include "knowledge/report.h"

#include <nlohmann/json.hpp>

#include <cstdio>

namespace kvp::knowledge {

std::string resultToJson(const GroundTask& task, const PlanResult& result, const TimingRegistry* timing, int indent) {
  nlohmann::ordered_json j;
  j["status"] = toString(result.status);
  j["plan"] =
      result.plan.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json::parse(result.plan.toJson());
  PlanShape shape = result.plan.shape();
  nlohmann::ordered_json stats;
  stats["expanded"] = result.stats.expanded;
  stats["generated"] = result.stats.generated;
  stats["shared"] = result.stats.shared;
  stats["time_ms"] = result.stats.time_ms;
  stats["actions"] = shape.actions;
  stats["branches"] = shape.branches;
  stats["leaves"] = shape.leaves;
  stats["depth"] = shape.depth;
  stats["nodes"] = result.plan.nodes.size();  // distinct plan nodes (shared subplans once)
  stats["peak_memory_bytes"] = result.stats.peak_memory_bytes;
  if (!result.stats.limit.empty()) stats["limit"] = result.stats.limit;
  nlohmann::ordered_json externs = nlohmann::ordered_json::object();
  for (const auto& [name, counts] : task.externCountsByName()) {
    nlohmann::ordered_json e;
    e["calls"] = counts.first;
    e["cache_hits"] = counts.second;
    if (timing) e["ms"] = timing->get("planning/externs/" + name).millis();
    externs[name] = e;
  }
  stats["externs"] = externs;
  if (timing) {
    nlohmann::ordered_json t = nlohmann::ordered_json::object();
    for (const auto& e : timing->entries()) t[e.name] = {{"ms", e.millis()}, {"count", e.count}};
    stats["timing"] = t;
  }
  j["stats"] = stats;
  return j.dump(indent);
}

std::string resultSummary(const GroundTask& task, const PlanResult& result) {
  PlanShape shape = result.plan.shape();
  char line[512];
  std::snprintf(line, sizeof line,
                "status: %s%s%s\nplan: %lld actions, %lld branches, %lld leaves, depth %d (%zu distinct nodes)\n"
                "search: %lld expanded, %lld generated, %lld shared, %.3f ms\n",
                toString(result.status), result.stats.limit.empty() ? "" : " (limit: ",
                result.stats.limit.empty() ? "" : (result.stats.limit + ")").c_str(),
                static_cast<long long>(shape.actions), static_cast<long long>(shape.branches),
                static_cast<long long>(shape.leaves), shape.depth, result.plan.nodes.size(),
                static_cast<long long>(result.stats.expanded), static_cast<long long>(result.stats.generated),
                static_cast<long long>(result.stats.shared), result.stats.time_ms);
  std::string out = line;
  for (const auto& [name, counts] : task.externCountsByName()) {
    std::snprintf(line, sizeof line, "extern %s: %lld calls, %lld cache hits\n", name.c_str(),
                  static_cast<long long>(counts.first), static_cast<long long>(counts.second));
    out += line;
  }
  for (const auto& note : task.problem().notes) out += "note: " + note + "\n";
  return out;
}

}  // namespace kvp::knowledge
