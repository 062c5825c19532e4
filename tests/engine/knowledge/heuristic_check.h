#pragma once
// The relaxed-plan heuristic's two propagations compared on random walks
// (knowledge/heuristics/relaxed_plan.h), for the knowledge tests and the
// scene tests.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <utility>
#include <vector>

#include "knowledge/heuristics/relaxed_plan.h"
#include "knowledge/task.h"

namespace kvp::knowledge::testing {

// Random walks from the initial state: at each state both propagations are
// compared (every fact's cost; and where the task has no exclusive-or rules,
// the estimate and the helpful actions), then an applicable action is
// taken, or a sensed outcome.
inline void compareOnWalks(const GroundTask& task, const std::string& name, int walks, int steps, bool some_finite) {
  RelaxedPlanHeuristic fast(task), reference(task, RelaxedPlanHeuristic::Propagation::kSweep);
  std::mt19937 rng(11);
  int compared = 0, finite = 0;
  for (int w = 0; w < walks; ++w) {
    KState s = task.initial();
    for (int step = 0; step < steps; ++step) {
      const int h = fast.evaluate(s), expected = reference.evaluate(s);
      ASSERT_EQ(fast.factCosts(), reference.factCosts()) << name << ", walk " << w << " step " << step;
      ASSERT_EQ(h == RelaxedPlanHeuristic::kDeadEnd, expected == RelaxedPlanHeuristic::kDeadEnd) << name;
      if (task.clauses().empty()) {  // no exclusive-or rules that tie as achievers: the same relaxed plan
        ASSERT_EQ(h, expected) << name << ", walk " << w << " step " << step;
        for (int a = 0; a < static_cast<int>(task.actions().size()); ++a)
          ASSERT_EQ(fast.preferred(a), reference.preferred(a)) << name << ": " << task.actionName(task.actions()[a]);
      }
      ++compared;
      finite += h != RelaxedPlanHeuristic::kDeadEnd;
      std::vector<BranchPoint> branches;
      task.branchPoints(s, branches);
      if (!branches.empty() && rng() % 3 == 0) {
        std::vector<std::pair<std::string, KState>> outcomes;
        task.branchOutcomes(s, branches[rng() % branches.size()], outcomes);
        if (!outcomes.empty()) {
          s = outcomes[rng() % outcomes.size()].second;
          continue;
        }
      }
      std::vector<const GroundAction*> applicable;
      for (const GroundAction& a : task.actions())
        if (task.applicable(a, s)) applicable.push_back(&a);
      if (applicable.empty()) break;
      KState next;
      if (!task.apply(*applicable[rng() % applicable.size()], s, next)) break;
      s = std::move(next);
    }
  }
  EXPECT_GE(compared, walks) << name;
  if (some_finite) {
    EXPECT_GT(finite, 0) << name << ": every state a dead end";
  }
}

}  // namespace kvp::knowledge::testing
