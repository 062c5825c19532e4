#pragma once
// Plan improvement: a valid plan made shorter on every branch, never
// longer, by taking out actions the rest of the plan does not need — one
// action at a time, or two on one stretch of plan (a pick-up and the
// put-down that undoes it, a park and the move that follows). Every change
// is checked at the knowledge level from every state the plan reaches the
// changed node with, before it is kept; the result is a valid plan (the
// caller validates it again, as every plan found is). Anytime: it stops at
// its time budget with what it has.

#include <atomic>
#include <cstdint>

#include "knowledge/plan.h"
#include "knowledge/task.h"

namespace kvp::knowledge {

struct ImproveOptions {
  std::int64_t timeout_ms = 1000;             // 0: no limit
  int window = 4;                             // the second action of a pair at most this many steps after the first
  std::int64_t max_replayed = 2'000'000;      // (node, state) pairs replayed at most; beyond, stop
  const std::atomic<bool>* cancel = nullptr;  // set to true to stop
  // Sensing moved up into the stretch before it where what follows an
  // outcome then goes in fewer steps, with the stretch re-ordered
  // (reorder.h); the plan's nodes grow by at most `max_growth` times.
  bool reorder = true;
  double max_growth = 1.75;
};

struct ImproveStats {
  std::int64_t removed = 0;    // action nodes taken out
  std::int64_t reordered = 0;  // actions fewer by re-ordering, summed over the outcomes of each change
  std::int64_t tried = 0;      // changes checked
  int depth_before = 0, depth_after = 0;
  std::int64_t actions_before = 0, actions_after = 0;  // PlanShape::actions (as a tree)
  double time_ms = 0;
  bool complete = true;  // false: stopped at a limit before trying every change
};

// `plan` (valid for `task`) with actions taken out; `plan` itself when
// nothing can go. A plan the task cannot read (unknown action names) is
// returned as it is.
Plan improvePlan(const GroundTask& task, const Plan& plan, const ImproveOptions& options = {},
                 ImproveStats* stats = nullptr);

}  // namespace kvp::knowledge
