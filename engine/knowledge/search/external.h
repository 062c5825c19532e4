#pragma once
// A Planner that runs an external classical planner on the deterministic
// fragment of the task (pddl_export.h), with Fast Downward's command-line
// conventions: in a fresh working folder,
//
//   COMMAND... domain.pddl problem.pddl ARGS...
//
// and the plan read back from `sas_plan` (or, for anytime configurations,
// the last `sas_plan.N`): one "(action arg ...)" per line, ';' comments.
// Names are matched case-insensitively (Fast Downward lower-cases them).
//
// Outcomes: a plan file that replays at the knowledge level -> kSolved (a
// linear plan); a plan that does not (it relied on what the fragment
// approximates, e.g. a sensing precondition) -> kUnsolvable with the reason
// in stats.limit; exit codes 10, 11 (Fast Downward: unsolvable) ->
// kUnsolvable; 12, 20-23 (incomplete search, out of memory or time) and our
// own timeout (SearchLimits::timeout_ms, the planner is killed) -> kLimit.
// Throws NotFoundError when the command is not on PATH, ValidationError for
// any other failure (the message quotes the end of the planner's output).

#include <string>
#include <vector>

#include "knowledge/search/search.h"

namespace kvp::knowledge {

struct ExternalPlannerOptions {
  std::vector<std::string> command = {"fast-downward.py"};         // argv before the two files (PATH lookup)
  std::vector<std::string> args = {"--search", "astar(lmcut())"};  // argv after them
  std::string
      work_dir;  // where to write the files and run; empty: a fresh folder under the system temp dir, removed after
};

class ExternalPlanner : public Planner {
 public:
  explicit ExternalPlanner(ExternalPlannerOptions options = {}) : options_(std::move(options)) {}
  PlanResult solve(const GroundTask& task, const SearchLimits& limits) override;

 private:
  ExternalPlannerOptions options_;
};

// Reads Fast Downward's plan format into a linear Plan with the task's own
// spelling of action and constant names. Throws ValidationError naming
// `file`:line for a line that is not a ground action of the task.
Plan readSasPlan(const GroundTask& task, const std::string& text, const std::string& file = "sas_plan");

}  // namespace kvp::knowledge
