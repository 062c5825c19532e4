// The search family's front: names, the factory, and the heuristic the
// knowledge-level searches are given (they see only the Evaluator
// interface).

#include <memory>

#include "core/error.h"
#include "knowledge/heuristics/relaxed_plan.h"
#include "knowledge/search/search_common.h"

namespace kvp::knowledge {

SearchKind parseSearchKind(const std::string& name) {
  if (name == "dfs") return SearchKind::kDepthFirst;
  if (name == "bfs") return SearchKind::kBreadthFirst;
  if (name == "best") return SearchKind::kBestFirst;
  throw ValidationError("unknown search '" + name + "' (expected dfs, bfs or best)");
}

const char* toString(SearchKind kind) {
  switch (kind) {
    case SearchKind::kDepthFirst: return "dfs";
    case SearchKind::kBreadthFirst: return "bfs";
    case SearchKind::kBestFirst: return "best";
  }
  return "?";
}

const char* toString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSolved: return "solved";
    case PlanStatus::kUnsolvable: return "unsolvable";
    case PlanStatus::kLimit: return "limit";
    case PlanStatus::kCancelled: return "cancelled";
  }
  return "?";
}

PlanResult plan(const GroundTask& task, SearchKind kind, const SearchLimits& limits) {
  return makePlanner(kind)->solve(task, limits);
}

EvaluatorFactory relaxedPlanEvaluator() {
  return [](const GroundTask& task) { return std::make_unique<RelaxedPlanHeuristic>(task); };
}

std::unique_ptr<Planner> makePlanner(SearchKind kind, EvaluatorFactory evaluator) {
  if (!evaluator) evaluator = relaxedPlanEvaluator();
  switch (kind) {
    case SearchKind::kDepthFirst: return detail::makeDepthFirstPlanner(false, std::move(evaluator));
    case SearchKind::kBreadthFirst: return detail::makeDepthFirstPlanner(true, std::move(evaluator));
    case SearchKind::kBestFirst: return detail::makeBestFirstPlanner(std::move(evaluator));
  }
  return detail::makeDepthFirstPlanner(false, std::move(evaluator));
}

}  // namespace kvp::knowledge
