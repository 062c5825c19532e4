#pragma once
// When each action of a walk may start (the Executor, executor.h).
//
// A walk is the action nodes of one plan in the order the walk reaches them
// (plan order, along the outcomes sensed so far). Where a branch of the
// plan's schedule (kvp/schedule.h) runs through the walk, an action waits for
// the actions that end before it starts in that schedule, whatever their
// plan order, and starts at its planned offset from its timed partners; so
// no two actions run at once that the schedule did not check together.
// Past the scheduled part (a schedule lists at most max_branches branches),
// an action waits for every action before it: one at a time, as the planner
// checked the plan.
#include <cstddef>
#include <vector>

#include "kvp/schedule.h"

namespace kvp::execution {

struct StartWaits {
  std::vector<std::size_t> ended;  // walk positions whose actions must have ended
  struct Timed {
    std::size_t position;  // a timed partner (ScheduledAction::timed_with), on the walk
    double offset;         // s of plan time after its start
  };
  std::vector<Timed> timed;
  bool scheduled = false;     // from the schedule (false: one at a time)
  double start = 0, end = 0;  // s on the branch's clock, when scheduled
  // A branch of the schedule that agrees with the walk has an action past
  // the walk (beyond a branch not sensed yet) that ends before this one
  // starts, or is its timed partner: it waits until the walk gets there.
  bool hold = false;
};

// Per position of `walk`; `schedule` may be null. Where several scheduled
// branches agree with the walk (its outcomes so far), each one's waits count.
std::vector<StartWaits> startWaits(const Schedule* schedule, const std::vector<int>& walk);

}  // namespace kvp::execution
