#pragma once
// Internal to engine/kvp (see session_geometry.h): computing a plan's
// schedule (kvp/schedule.h) and re-checking one.
#include <string>

#include "knowledge/plan.h"
#include "kvp/scene.h"
#include "kvp/schedule.h"
#include "kvp/session.h"
#include "kvp/session_geometry.h"

namespace kvp::detail {

// @throws kvp::ValidationError unless margin in (0, 1) m, step in (0, 1] s,
// slack in [0, 10] s and max_branches >= 1 (a check that could not end).
void checkScheduleOptions(const ScheduleOptions& options);

// The schedule of every branch of `result`'s plan (up to options.max_branches).
Schedule schedulePlan(const ScenePlanResult& result, const Scene& scene, const Geometry& g,
                      const ScheduleOptions& options);

// Session::recheckSchedule: samples the branch on its clock every
// options.step and checks each pair of arms, moving or parked, for contact
// within the scene's clearance; checks that no arm runs two actions at once
// and that actions sharing an object or a location do not overlap. Returns
// "" or the first failure, with the time and the actions.
std::string recheckSchedule(const BranchSchedule& branch, const ScenePlanResult& result, const Scene& scene,
                            const Geometry& g, const ScheduleOptions& options);

}  // namespace kvp::detail
