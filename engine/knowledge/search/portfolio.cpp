#include "knowledge/search/portfolio.h"

#include <algorithm>
#include <chrono>

#include "core/error.h"
#include "core/timing.h"
#include "knowledge/search/belief_search.h"

namespace kvp::knowledge {

PortfolioPlanner::PortfolioPlanner(std::shared_ptr<const WorldModel> worlds, WorldLimits world_limits)
    : worlds_(std::move(worlds)), world_limits_(world_limits) {}

PlanResult PortfolioPlanner::solve(const GroundTask& task, const SearchLimits& limits) {
  const auto start = std::chrono::steady_clock::now();
  // With a world search to fall back on, dfs gets half the time: where it
  // runs into the limit, the world search still gets its turn.
  SearchLimits knowledge_level = limits;
  if (worlds_ && limits.timeout_ms > 0) knowledge_level.timeout_ms = std::max<std::int64_t>(1, limits.timeout_ms / 2);
  PlanResult first = makePlanner(SearchKind::kDepthFirst)->solve(task, knowledge_level);
  first.stats.search = "dfs";
  if (first.status == PlanStatus::kSolved || first.status == PlanStatus::kCancelled || !worlds_) return first;

  SearchLimits rest = limits;
  if (limits.timeout_ms > 0) {
    const auto spent = static_cast<std::int64_t>(millisSince(start));
    if (spent >= limits.timeout_ms) return first;
    rest.timeout_ms = limits.timeout_ms - spent;
  }
  PlanResult second;
  try {
    second = WorldPlanner(worlds_, world_limits_).solve(task, rest);
  } catch (const UnsupportedError& e) {
    // The world search cannot decide; a knowledge-level "unsolvable" may be
    // the translation's approximation, so it is not an answer.
    if (first.status == PlanStatus::kUnsolvable) {
      first.status = PlanStatus::kLimit;
      first.stats.limit = "the knowledge level found no plan and the world search cannot run: " + e.message();
    }
    return first;
  }
  second.stats.search = "world";
  second.stats.expanded += first.stats.expanded;
  second.stats.generated += first.stats.generated;
  second.stats.peak_memory_bytes = std::max(second.stats.peak_memory_bytes, first.stats.peak_memory_bytes);
  second.stats.time_ms = millisSince(start);
  if (second.status == PlanStatus::kSolved || second.status == PlanStatus::kCancelled) return second;
  if (second.status == PlanStatus::kUnsolvable && first.status == PlanStatus::kUnsolvable) return second;
  // One of them stopped at a limit: no plan found, none proven impossible.
  second.status = PlanStatus::kLimit;
  if (second.stats.limit.empty()) second.stats.limit = first.stats.limit;
  return second;
}

}  // namespace kvp::knowledge
