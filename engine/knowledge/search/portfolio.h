#pragma once
// The default search ("auto"): a portfolio that answers what its best
// member can. Depth-first first (goals one at a time, then the whole goal:
// SearchLimits::focus_goals). Where it finds no plan of a PDDL problem, the
// knowledge-level translation may be what failed (it approximates some
// constructs: docs/pddl.md), so the belief-state search over the problem's
// worlds (belief_search.h) tries, with the time that is left (dfs gets at
// most half of a timeout when that fallback exists). "unsolvable"
// only when every member that ran says so; a member that cannot run
// (too many worlds) turns a knowledge-level "unsolvable" into "limit".

#include <memory>

#include "knowledge/search/search.h"
#include "knowledge/world.h"

namespace kvp::knowledge {

class PortfolioPlanner : public Planner {
 public:
  // `worlds`: the task's PDDL at the world level, or null (no world search).
  explicit PortfolioPlanner(std::shared_ptr<const WorldModel> worlds = nullptr, WorldLimits world_limits = {});
  PlanResult solve(const GroundTask& task, const SearchLimits& limits) override;

 private:
  std::shared_ptr<const WorldModel> worlds_;
  WorldLimits world_limits_;
};

}  // namespace kvp::knowledge
