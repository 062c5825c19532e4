#pragma once
// What a search knows of a heuristic (Fast Downward's Evaluator): an
// estimate of the number of actions from a knowledge state to the goal, or
// kDeadEnd where no plan can exist, and the actions the estimate used. The
// searches (search/) see only this interface; search/search.cpp picks the
// concrete heuristic (heuristics/relaxed_plan.h).

#include <functional>
#include <limits>
#include <memory>

#include "knowledge/task.h"

namespace kvp::knowledge {

class Evaluator {
 public:
  static constexpr int kDeadEnd = std::numeric_limits<int>::max();

  virtual ~Evaluator() = default;
  // Estimated actions to the goal from `s`, or kDeadEnd (a proof that no
  // plan exists from `s`: searches prune it).
  virtual int evaluate(const KState& s) = 0;
  // After evaluate(): whether ground action `action` is one the estimate
  // used (FF's "helpful" actions, tried first); false when it does not say.
  virtual bool preferred(int action) const {
    (void)action;
    return false;
  }
};

// Makes an evaluator for one search over `task`; an evaluator keeps scratch
// of its own and is used by one thread.
using EvaluatorFactory = std::function<std::unique_ptr<Evaluator>(const GroundTask& task)>;

}  // namespace kvp::knowledge
