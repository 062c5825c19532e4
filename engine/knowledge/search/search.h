#pragma once
// The searches over knowledge states. A search returns a status with its
// result (OMPL-style): "no plan" and "limit reached" are outcomes, not
// exceptions. The same task and limits always give the same plan.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "knowledge/heuristics/evaluator.h"
#include "knowledge/plan.h"
#include "knowledge/task.h"

namespace kvp::knowledge {

enum class SearchKind {
  kDepthFirst,    // "dfs": depth-first with heuristic ordering (fast; PKS's default)
  kBreadthFirst,  // "bfs": fewest steps on the longest branch (PKS's breadth-first)
  kBestFirst,     // "best": AO*-style best-first AND-OR search, relaxed-plan heuristic
  kWorld,         // "world": over explicit belief states, for PDDL (search/belief_search.h)
  kExternal,      // "external": a classical planner on the deterministic fragment (search/external.h)
  kAuto,          // "auto" (the default): dfs, then the world search where the knowledge level found
                  // no plan of a PDDL problem (search/portfolio.h)
};

// The kinds by name, in the order above.
const std::vector<SearchKind>& allSearchKinds();
// "dfs" | "bfs" | "best" | "world" | "external" | "auto", or, with `allowed`, one of
// those; throws ValidationError naming the ones allowed otherwise.
SearchKind parseSearchKind(const std::string& name);
SearchKind parseSearchKind(const std::string& name, const std::vector<SearchKind>& allowed);
const char* toString(SearchKind kind);

// What an action costs where it is taken (a motion's time, from geometry).
// Best-first search minimises the sum of them on the costliest branch; the
// other searches ignore them. The heuristic's action counts are scaled by
// `least` (0: by the cheapest cost above 0 among the first state's actions).
struct ActionCosts {
  std::function<double(const GroundTask& task, const GroundAction& action, const KState& state)> of;  // >= 0
  double least = 0;
};

struct SearchLimits {
  std::int64_t max_nodes = 2'000'000;                   // expanded knowledge states
  int max_depth = 1024;                                 // actions on one branch (doors15 needs 272)
  std::int64_t timeout_ms = 0;                          // 0: none
  std::size_t max_memory_bytes = std::size_t{4} << 30;  // states kept by the search
  const std::atomic<bool>* cancel = nullptr;            // set to true to stop the search
  // Branch on a goal-relevant Kw/Kv fact as soon as a state has one, instead
  // of also trying every action first. Branching costs nothing and knowing
  // more enables more, so this loses plans only in domains whose actions
  // require *not* knowing a fact that has just been sensed (docs/language.md).
  bool eager_branching = true;
  // Work on the goal's conjuncts one at a time, in the goal's order (dfs):
  // a state tries only the actions and branches relevant to its first
  // conjunct that does not hold. Sensing then happens when that conjunct
  // needs it, object by object, and independent objects get subplans that
  // shared subplans (Footprint) can join. Incomplete on its own: dfs
  // searches again without it when it finds no plan.
  bool focus_goals = true;
  // Best-first: minimise the worst branch's cost under these instead of its
  // number of actions (null: every action costs 1).
  std::shared_ptr<const ActionCosts> costs;
};

enum class PlanStatus { kSolved, kUnsolvable, kLimit, kCancelled };
const char* toString(PlanStatus status);

struct SearchStats {
  std::int64_t expanded = 0;   // states whose successors were generated
  std::int64_t generated = 0;  // successor states produced (actions and branch outcomes)
  std::int64_t shared = 0;     // branch outcomes given a subplan found for another state (Footprint)
  double time_ms = 0;
  std::size_t peak_memory_bytes = 0;  // states held by the search at its peak
  std::string limit;                  // which limit stopped the search ("nodes", "time", "memory", "depth")
  std::string search;                 // the search that produced the result ("dfs", "world", ...)
};

struct PlanResult {
  PlanStatus status = PlanStatus::kUnsolvable;
  Plan plan;
  SearchStats stats;
};

class Planner {
 public:
  virtual ~Planner() = default;
  virtual PlanResult solve(const GroundTask& task, const SearchLimits& limits) = 0;
};

// The knowledge-level search `kind` (dfs, bfs or best), guided by
// `evaluator` (default: the relaxed-plan heuristic, relaxedPlanEvaluator()).
// World and external searches need more than a task: the plan pipeline
// (solve.h) makes them; here they throw ValidationError.
std::unique_ptr<Planner> makePlanner(SearchKind kind, EvaluatorFactory evaluator = {});
EvaluatorFactory relaxedPlanEvaluator();

// Convenience: makePlanner(kind)->solve(task, limits).
PlanResult plan(const GroundTask& task, SearchKind kind, const SearchLimits& limits = {});

}  // namespace kvp::knowledge
