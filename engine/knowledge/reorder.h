#pragma once
// Re-ordering a stretch of plan (actions only, no branch) so that it needs
// fewer moves that only reposition an agent. A repositioning action is one
// whose every effect sets a function's value and nothing else (the
// bartender's park(r): armAt(r) = home). In a plan made one goal at a
// time, such moves clear the way for the next agent (an arm parks so that
// the next one can take the bottle it put down); with the stretch's other
// actions taken in another order (the arm picks up its next bottle
// instead), many are not needed at all.
//
// The stretch is replayed greedily: the first of its other actions, in
// their order, that applies is taken next; when none applies, one of the
// stretch's repositioning actions that makes one apply is (the one whose
// agent the rest of the stretch needs last). The result must end in a
// state the rest of the plan accepts (`fits_after`); if it does not, the
// repositioning actions that apply are added at the end, one at a time,
// while the length allows.

#include <functional>
#include <optional>
#include <vector>

#include "knowledge/task.h"

namespace kvp::knowledge {

// Every effect sets or clears a function's value (kAssign, kUnassign).
bool repositionsOnly(const GroundAction& a);

// `stretch` re-ordered from `start`: indices into it (a repositioning
// action may be used more or fewer times than it appears, the others once
// each), at most `max_length` long, the last state accepted by
// `fits_after`; nothing when no such order is found.
std::optional<std::vector<int>> reorderStretch(const GroundTask& task, const std::vector<const GroundAction*>& stretch,
                                               const KState& start, std::size_t max_length,
                                               const std::function<bool(const KState&)>& fits_after);

}  // namespace kvp::knowledge
