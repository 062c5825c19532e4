#include "knowledge/report.h"

#include <cstdio>

namespace kvp::knowledge {

using nlohmann::ordered_json;

ordered_json toJson(const TimingRegistry& timing) {
  ordered_json t = ordered_json::object();
  for (const auto& e : timing.entries()) t[e.name] = {{"ms", e.millis()}, {"count", e.count}};
  return t;
}

ordered_json toJson(const Solution& solution) {
  const PlanResult& result = solution.result;
  ordered_json j;
  j["status"] = toString(result.status);
  j["plan"] = result.plan.empty() ? ordered_json(nullptr) : result.plan.toJson();
  const PlanShape shape = result.plan.shape();
  ordered_json stats;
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
  if (!result.stats.search.empty()) stats["search"] = result.stats.search;
  if (solution.improved) {
    const ImproveStats& i = *solution.improved;
    stats["improved"] = {{"removed", i.removed},           {"reordered", i.reordered},           {"tried", i.tried},
                         {"depth_before", i.depth_before}, {"actions_before", i.actions_before}, {"ms", i.time_ms},
                         {"complete", i.complete}};
  }
  if (solution.anytime) {
    const AnytimeStats& a = *solution.anytime;
    stats["anytime"] = {
        {"rounds", a.rounds}, {"depth_before", a.depth_before}, {"ms", a.time_ms}, {"complete", a.complete}};
  }
  if (!result.stats.limit.empty()) stats["limit"] = result.stats.limit;
  ordered_json externs = ordered_json::object();
  for (const ExternCount& e : solution.externs) {
    externs[e.name] = {{"calls", e.calls}, {"cache_hits", e.cache_hits}, {"ms", e.ms}};
  }
  stats["externs"] = std::move(externs);
  if (solution.timing) stats["timing"] = toJson(*solution.timing);
  j["stats"] = std::move(stats);
  if (!solution.warnings.empty()) j["warnings"] = solution.warnings;
  return j;
}

std::string summary(const Solution& solution) {
  const PlanResult& result = solution.result;
  const PlanShape shape = result.plan.shape();
  char line[512];
  std::snprintf(line, sizeof line,
                "status: %s%s%s\nplan: %lld actions, %lld branches, %lld leaves, depth %d (%zu distinct nodes)\n"
                "search: %s%s%lld expanded, %lld generated, %lld shared, %.3f ms\n",
                toString(result.status), result.stats.limit.empty() ? "" : " (limit: ",
                result.stats.limit.empty() ? "" : (result.stats.limit + ")").c_str(),
                static_cast<long long>(shape.actions), static_cast<long long>(shape.branches),
                static_cast<long long>(shape.leaves), shape.depth, result.plan.nodes.size(),
                result.stats.search.c_str(), result.stats.search.empty() ? "" : ", ",
                static_cast<long long>(result.stats.expanded), static_cast<long long>(result.stats.generated),
                static_cast<long long>(result.stats.shared), result.stats.time_ms);
  std::string out = line;
  for (const ExternCount& e : solution.externs) {
    std::snprintf(line, sizeof line, "extern %s: %lld calls, %lld cache hits\n", e.name.c_str(),
                  static_cast<long long>(e.calls), static_cast<long long>(e.cache_hits));
    out += line;
  }
  for (const auto& note : solution.notes) out += "note: " + note + "\n";
  for (const auto& warning : solution.warnings) out += "warning: " + warning + "\n";
  return out;
}

}  // namespace kvp::knowledge
