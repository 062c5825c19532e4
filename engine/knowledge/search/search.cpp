// The search family's front: names, the factory, and the heuristic the
// knowledge-level searches are given (they see only the Evaluator
// interface).

#include <memory>

#include "core/error.h"
#include "knowledge/heuristics/relaxed_plan.h"
#include "knowledge/search/search_common.h"

namespace kvp::knowledge {

const std::vector<SearchKind>& allSearchKinds() {
  static const std::vector<SearchKind> kinds = {SearchKind::kDepthFirst, SearchKind::kBreadthFirst,
                                                SearchKind::kBestFirst,  SearchKind::kWorld,
                                                SearchKind::kExternal,   SearchKind::kAuto};
  return kinds;
}

SearchKind parseSearchKind(const std::string& name) { return parseSearchKind(name, allSearchKinds()); }

SearchKind parseSearchKind(const std::string& name, const std::vector<SearchKind>& allowed) {
  for (SearchKind k : allowed) {
    if (name == toString(k)) return k;
  }
  std::string list;
  for (std::size_t i = 0; i < allowed.size(); ++i) {
    list += (i == 0 ? "" : i + 1 == allowed.size() ? " or " : ", ") + std::string(toString(allowed[i]));
  }
  throw ValidationError("unknown search '" + name + "' (expected " + list + ")");
}

const char* toString(SearchKind kind) {
  switch (kind) {
    case SearchKind::kDepthFirst: return "dfs";
    case SearchKind::kBreadthFirst: return "bfs";
    case SearchKind::kBestFirst: return "best";
    case SearchKind::kWorld: return "world";
    case SearchKind::kExternal: return "external";
    case SearchKind::kAuto: return "auto";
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
    case SearchKind::kWorld:
    case SearchKind::kExternal:
    case SearchKind::kAuto: break;
  }
  throw ValidationError(std::string("search '") + toString(kind) +
                        "' is not a knowledge-level search: plan through solveTask (knowledge/solve.h)");
}

}  // namespace kvp::knowledge
