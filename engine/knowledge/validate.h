#pragma once
// Replays a plan at the knowledge level: from the initial knowledge state
// down every branch, checking each action's precondition, that each branch
// is on something known-whether (or known-value) and covers every outcome
// consistent with the knowledge, and the goal at every leaf. A subplan
// that several branches share is replayed again only from a state that
// differs from the earlier ones on the subplan's footprint (task.h), which
// the replay computes from the plan itself.

#include <string>

#include "knowledge/plan.h"
#include "knowledge/task.h"

namespace kvp::knowledge {

struct PlanCheck {
  bool valid = true;
  int node = -1;            // the first failing node
  std::string path;         // how the replay got there: "nodes[0] senseIfEmpty(..) > nodes[1] isEmpty(b0)=true > ..."
  std::string message;      // what failed
  std::int64_t steps = 0;   // nodes replayed (a shared subplan once per state that differs on its footprint)
  std::int64_t leaves = 0;  // leaves reached over all paths, as a tree

  std::string str() const { return valid ? "valid" : "invalid at " + path + ": " + message; }
};

PlanCheck validatePlan(const GroundTask& task, const Plan& plan);

// A plan node read against `task`: its ground action (name, arity,
// constants, types) or branch point, or why it cannot be read.
struct ResolvedNode {
  bool ok = false;
  std::string call;   // "move(p1, p2)"
  std::string error;  // when not ok
  GroundAction action;
  BranchPoint branch;
};
ResolvedNode resolveNode(const GroundTask& task, const PlanNode& node);

// "name(a, b)" → name and args; false if malformed.
bool splitGroundName(const std::string& text, std::string& name, std::vector<std::string>& args);

}  // namespace kvp::knowledge
