#pragma once
// The one plan pipeline (OMPL's SimpleSetup): ground -> search -> validate
// -> stats, for a parsed task whose externs a registry answers. kvp-server,
// `kvp plan` and kvp::Session (which adds motions and their re-check on a
// scene) all plan through solveTask, so that they behave alike.
//
// Outcomes are values: Solution::result.status says solved, unsolvable,
// limit or cancelled. Exceptions are for bad input (a search the task
// cannot run, a PDDL world model missing) and for a plan that fails its own
// validation (ErrorCode::kInternal: a bug).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/timing.h"
#include "knowledge/extern.h"
#include "knowledge/improve.h"
#include "knowledge/parser.h"
#include "knowledge/search/external.h"
#include "knowledge/search/search.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "knowledge/world.h"

namespace kvp::knowledge {

struct SolveOptions {
  SearchKind search = SearchKind::kAuto;
  SearchLimits limits;
  GroundingOptions grounding;
  // Replay the plan found at the knowledge level (validate.h); one that
  // fails is a kInternal error. World-search plans are checked in every
  // world instead (the knowledge level may not follow them).
  bool validate = true;
  // PDDL at the world level: what SearchKind::kWorld (and kAuto, where the
  // knowledge level finds no plan) plans over, and what check_worlds runs
  // the plan in.
  std::shared_ptr<const WorldModel> worlds;
  bool check_worlds = false;  // also run the plan found in every initial world (needs `worlds`)
  WorldLimits world_limits;
  ExternalPlannerOptions external;  // SearchKind::kExternal
  // Take out of the plan found what it does not need (improve.h), within
  // improve_ms (and what is left of limits.timeout_ms). Default: for the
  // auto search's knowledge-level plans only.
  std::optional<bool> improve;
  std::int64_t improve_ms = 1000;
  // With improve: also re-order stretches of plan around sensing so that
  // fewer moves that only reposition an arm are needed
  // (ImproveOptions::reorder; docs/language.md 4.5a): fewer actions, the
  // same motion time. false keeps the order the search found.
  bool reorder = true;
  // Anytime: once a plan is found, search again, with the same search and
  // its depth bound one below the plan's longest branch, while that finds
  // one, for up to anytime_ms in all (and what is left of
  // limits.timeout_ms); the plan with the shortest longest branch is kept
  // (and then improved). 0: off. Knowledge-level searches only.
  std::int64_t anytime_ms = 0;
  // Keep the ground model in Solution::ground, for later replays of plans
  // on the same task (a GroundTask over it) without grounding again.
  bool keep_ground = false;
};

// Calls of one extern during a plan request.
struct ExternCount {
  std::string name;
  std::int64_t calls = 0;       // answered by the registry
  std::int64_t cache_hits = 0;  // answered from the cache
  double ms = 0;                // time in the registry (0 unless timed)
};

// What the anytime rounds did (SolveOptions::anytime_ms).
struct AnytimeStats {
  int rounds = 0;        // searches after the first
  int depth_before = 0;  // the first plan's longest branch
  int depth_after = 0;   // the kept plan's
  double time_ms = 0;
  bool complete = false;  // the last round found no shorter plan (rather than running out of time)
};

// What planning produced, as values; JSON and text only at the edge
// (report.h: toJson, summary).
struct Solution {
  PlanResult result;  // status, plan, search stats
  SearchKind search = SearchKind::kDepthFirst;
  std::vector<ExternCount> externs;           // in the domain's order
  std::vector<std::string> notes;             // what a front end approximated (Problem::notes)
  std::vector<std::string> warnings;          // what the caller should know of a plan that still solved
  std::optional<PlanCheck> check;             // the knowledge-level replay, when it ran
  std::optional<WorldCheck> world_check;      // the check in every world, when it ran
  std::optional<ImproveStats> improved;       // what the improvement pass took out, when it ran
  std::optional<AnytimeStats> anytime;        // the anytime rounds, when they ran
  std::shared_ptr<TimingRegistry> timing;     // "planning", "planning/grounding", "planning/search", ...
  std::shared_ptr<const GroundModel> ground;  // SolveOptions::keep_ground
};

// Plans `task` (which must outlive the call) with externs answered by
// `externs` (may be null when the domain declares none). Times go to
// `timing` (a new registry when null) and are kept in the Solution.
// @throws TypeError for an extern `externs` does not provide,
//   ValidationError for a world search or check without `worlds`,
//   Error(kInternal) for a plan that fails its validation.
Solution solveTask(const Task& task, ExternRegistry* externs, const SolveOptions& options,
                   std::shared_ptr<TimingRegistry> timing = nullptr);

// The externs of a problem's `extern-table:` section: every extern the
// domain declares is provided; the listed calls answer true, all others
// false.
TableExterns tableExterns(const Domain& domain, const Problem& problem);
// The same for a task whose problem must answer its externs. @throws ValidationError when the domain declares externs
// and the problem has no extern-table to answer them.
TableExterns problemExterns(const Task& task);

}  // namespace kvp::knowledge
