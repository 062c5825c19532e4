#pragma once
// Internal to engine/kvp (see session_geometry.h): a scene plan arranged for
// the arms at once (docs/schedule.md).
//
// A schedule keeps each arm's actions in plan order, so an arm that the plan
// sends to a hand-off first waits there while it could have served another
// bottle. arrangePlan rewrites the plan tree:
//  1. every sensing action moves to the front, so that the branches come
//     before anything moves and each leaf ends in one linear run of actions
//     (the tree is unfolded: one run per leaf);
//  2. within each run, one arm's episodes (from taking an object up to
//     putting it down again) swap places with an earlier episode of the same
//     arm wherever that shortens the run's makespan (hill climbing; each
//     candidate replayed at the knowledge level, externs included, before
//     its makespan is measured).
// The arranged plan is returned only if it is valid at the knowledge level
// (knowledge::validatePlan) and some leaf got faster; the caller builds its
// motions, re-checks them and schedules it as any plan.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>

#include "knowledge/plan.h"
#include "knowledge/task.h"
#include "kvp/session.h"
#include "kvp/session_geometry.h"

namespace kvp::detail {

struct ArrangeOptions {
  int max_leaves = 64;           // a plan with more leaves is left as it is
  std::size_t max_nodes = 4096;  // nor one that would unfold into more nodes
  int max_rounds = 16;           // improving swaps per leaf at most
};

struct ArrangeStats {
  int leaves = 0;           // runs arranged
  int swaps = 0;            // episode swaps kept
  int tried = 0;            // candidates replayed
  int measured = 0;         // candidates valid at the knowledge level, scheduled
  double worst_before = 0;  // s: the slowest run's makespan in plan order
  double worst_after = 0;   // and arranged
  std::string kept_as_is;   // why the plan was not arranged ("" if it was)
};

// A plan arranged (none: kept as it is) and what arranging it found, as
// Geometry::arranged_plans keeps it.
struct ArrangedPlan {
  std::optional<knowledge::Plan> plan;
  ArrangeStats stats;
};

// The makespan (s) of a linear plan with the arms at once, or +inf if it
// cannot be scheduled (its motions cannot be built or timed).
using MakespanOf = std::function<double(const knowledge::Plan& linear)>;

// `result`'s plan (valid for `task`) arranged as above, or nullopt (then
// stats.kept_as_is says why). `result.node_motion` tells each action's arm
// and gripper commands.
std::optional<knowledge::Plan> arrangePlan(const knowledge::GroundTask& task, const ScenePlanResult& result,
                                           const MakespanOf& makespan, const ArrangeOptions& options,
                                           ArrangeStats& stats);

// Session::plan's arrangement: `out` (solved, with its motions; `task` the
// ground task it was found on) takes the arranged plan when there is one
// (out.check replayed again; its motions then to be rebuilt by the caller),
// runs measured with `build_motions` (motions of a ScenePlanResult from its
// plan and start_at) and schedulePlan. The makespan of each run and each
// whole arrangement are kept with the scene's geometry (Geometry::
// run_makespans, arranged_plans), so that the same plan on the same scene
// is arranged once. Returns the stats (kept_as_is: why out is unchanged).
ArrangeStats arrangeScenePlan(ScenePlanResult& out, const knowledge::GroundTask& task, const Scene& scene,
                              const Geometry& g, const ScheduleOptions& options,
                              const std::function<void(ScenePlanResult&)>& build_motions);

}  // namespace kvp::detail
