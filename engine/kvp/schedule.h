#pragma once
// Both arms at once: a schedule of a scene plan's actions in which actions
// of different arms overlap in time where nothing forbids it (docs/schedule.md).
//
// Along each branch of the plan (root to leaf, the sensed outcomes fixed),
// actions are placed in plan order, each at the earliest time at which
//  - its arm has finished its previous action,
//  - every earlier action that shares an object or a location with it has
//    ended (what one action writes, the other reads: a bottle put down at
//    the hand-off before the other arm picks it up there),
//  - the sensing it follows has answered (a branch waits for its sense
//    result; only what comes after it waits),
//  - and it is free of the other arms at every moment: of their swept
//    volumes while they move, of their parked volumes while they stand.
//    Where two swept volumes meet, the overlap is still allowed if the two
//    motions, sampled on a common clock, keep apart at every moment and for
//    start offsets up to ScheduleOptions::slack either way.
// Starting after every earlier action has ended is always free (it is the
// sequential plan, which the planner checked), so every action has a place.
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace kvp {

struct ScheduleOptions {
  // m: concurrent arms keep this far apart beyond the scene's clearance; it
  // is also what the arms may close in between two samples of the
  // time-parameterised check, whose step is made small enough for that.
  double margin = 0.03;
  double step = 0.05;   // s: the longest step of the common clock (of the re-check too)
  double slack = 0.25;  // s: a time-separated overlap must also hold with either start this much later
  // s: a gripper command's time (open or close), counted in each action's
  // duration and on the common clock; the fake robot takes 0.2 s.
  double gripper_seconds = 0.2;
  int max_branches = 64;  // branches scheduled (a plan with more lists the first ones)
};

struct ScheduledAction {
  int node = -1;              // plan node
  std::string call;           // "pickUp(robotleft, bottle0, far_left)"
  std::string arm;            // its manipulator; "" for an action without motion (sensing)
  double start = 0, end = 0;  // s from the start of the branch
  std::vector<int> after;     // the nodes whose end it waits for (the binding ones)
  // Earlier-starting actions of other arms it overlaps only because their
  // timing keeps them apart (their swept volumes meet): an executor starts
  // it at its planned offset from theirs (Schedule::slack), or after they
  // have ended, which the schedule has also checked.
  std::vector<int> timed_with;
};

struct BranchSchedule {
  std::vector<std::pair<std::string, std::string>> outcomes;  // (sensed fact, outcome), in plan order
  std::vector<ScheduledAction> actions;                       // in plan order
  double makespan = 0;                                        // s: the last end
  double sequential = 0;                                      // s: the sum of the actions' durations (one at a time)
};

struct Schedule {
  std::vector<BranchSchedule> branches;
  std::int64_t branch_count = 0;  // of the plan (more than `branches` when capped)
  // Over the branches scheduled: pairs of actions of different arms that
  // overlap in time; pairs whose swept volumes meet (ordered, or kept apart
  // by their timing); places where an action waited for another arm's
  // volume (moving or parked) rather than for a fact.
  std::int64_t overlapping_pairs = 0;
  std::int64_t volumes_met = 0;
  std::int64_t time_separated = 0;
  std::int64_t volume_waits = 0;
  double worst_makespan = 0, worst_sequential = 0;  // of the branch with the longest makespan
  double slack = 0;                                 // s: ScheduleOptions::slack it was made with
  double gripper_seconds = 0;                       // s: ScheduleOptions::gripper_seconds it was made with
  // The plan arranged for the arms at once (ScenePlanRequest::arrange):
  // episodes swapped, and the slowest branch's makespan in the plan's own
  // order; or why it was left in its order ("" when not tried).
  int episode_swaps = 0;
  double plan_order_makespan = 0;
  std::string kept_in_plan_order;
};

// A summary line, then the branch with the longest makespan as a timeline:
//   arms at once: 6.1 s on the slowest branch, 9.8 s one at a time (0.62); ...
//     0.000 -  1.730 s  robotleft   pickUp(robotleft, bottle0, far_left)
std::string toText(const Schedule& schedule);

}  // namespace kvp
