#pragma once
// The belief-state planner behind the Planner interface (`--search world`):
// WorldModel::plan (world.h) over the PDDL files the task was read from.

#include <memory>

#include "knowledge/search/search.h"
#include "knowledge/world.h"

namespace kvp::knowledge {

// WorldModel::plan behind the Planner interface (the task it is given is
// not used: the model was read from the same PDDL files).
class WorldPlanner : public Planner {
 public:
  explicit WorldPlanner(std::shared_ptr<const WorldModel> model, WorldLimits limits = {});
  PlanResult solve(const GroundTask& task, const SearchLimits& limits) override;

 private:
  std::shared_ptr<const WorldModel> model_;
  WorldLimits limits_;
};

}  // namespace kvp::knowledge
