#pragma once
// The exact, world-level check of a contingent plan on a PDDL problem.
//
// The PDDL files are read a second time, at the world level and apart from
// the knowledge-level translation (pddl.h): a world is a set of true ground
// atoms. Every initial world the :init allows is enumerated (atoms stated are
// true; atoms in `unknown`, `oneof` and `or` are free, constrained by the
// `oneof` (exactly one) and `or` (at least one) clauses; every other atom is
// false), and the plan tree is run in each: at an action its precondition
// must hold in that world, then its effects apply (conditions evaluated
// before the action, deletes before adds, `nondet` forks the run); an
// action's `:observe` atoms are what that world shows the agent; at a branch
// on p the run follows p's value in that world, and the branch must be
// justified: runs that made the same observations on the way must agree on
// p (else the agent could not know which way to go — a sensing action is
// missing); at a leaf the goal must hold. Nothing here uses the knowledge
// state, so the check catches unsound inference.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "knowledge/plan.h"
#include "knowledge/search/search.h"  // PlanResult, SearchLimits

namespace kvp::knowledge {

namespace detail {
struct WorldData;  // world.cpp
}

struct WorldLimits {
  // Most initial worlds enumerated, and most runs (nondeterministic effects
  // fork a run); beyond it the check stops with kTooManyWorlds.
  std::int64_t max_worlds = std::int64_t{1} << 16;
};

struct WorldCheck {
  enum class Status { kValid, kInvalid, kTooManyWorlds };
  Status status = Status::kValid;
  std::int64_t worlds = 0;  // initial worlds enumerated
  std::int64_t runs = 0;    // runs that reached a leaf
  int node = -1;            // the first failing node
  std::string path;     // how the failing run got there: "nodes[0] ls(root, f1) > nodes[1] file_in_dir(f1, root)=true"
  std::string world;    // the failing world: its free atoms true initially
  std::string message;  // what failed

  bool valid() const { return status == Status::kValid; }
  // "valid (N worlds)", "invalid at PATH: MESSAGE (world: ...)", "too many worlds: ..."
  std::string str() const;
};

// A PDDL domain and problem read at the world level. Immutable after
// construction; validate() may be called from several threads.
class WorldModel {
 public:
  // Reads the domain text and the problem text (or, with no problem text, a
  // problem following the domain in the same text). Throws ParseError,
  // TypeError (unknown predicate, constant or type) or UnsupportedError
  // (numeric fluents, `either` types, ...) with file:line:column.
  static WorldModel fromPddl(std::string_view domain_text, const std::string& domain_file,
                             std::optional<std::string_view> problem_text = std::nullopt,
                             const std::string& problem_file = "");
  // As fromPddl, from files; throws NotFoundError / IoError for unreadable files.
  static WorldModel load(const std::string& domain_path, const std::optional<std::string>& problem_path = std::nullopt);

  WorldModel(WorldModel&&) noexcept;
  WorldModel& operator=(WorldModel&&) noexcept;
  ~WorldModel();

  // The number of initial worlds, or -1 if more than `max`.
  std::int64_t countWorlds(std::int64_t max = std::int64_t{1} << 16) const;

  // Runs `plan` in every initial world. A plan that names an action, object
  // or atom the problem does not have is invalid (not an exception). Throws
  // UnsupportedError for a domain construct the world model does not handle
  // (numeric effects, `oneof` effects).
  WorldCheck validate(const Plan& plan, const WorldLimits& limits = {}) const;

  // Plans over explicit belief states (search/belief_search.cpp) (the sets of states the agent cannot
  // tell apart), depth-first AND-OR search ordered by the additive
  // delete-relaxation estimate of the worst sampled state; identical
  // beliefs share one subplan. Sensing splits a belief by what each state
  // shows; every action must be applicable in every state of its belief.
  // For problems with few initial worlds (localize, doors, medpks, ...),
  // where the knowledge level loses what it cannot represent. Honours
  // max_nodes (beliefs expanded), max_depth, timeout_ms, max_memory_bytes
  // and cancel. Throws UnsupportedError when the :init allows more than
  // world_limits.max_worlds worlds or the domain grounds to more than
  // 200,000 actions.
  PlanResult plan(const SearchLimits& limits, const WorldLimits& world_limits = {}) const;

 private:
  explicit WorldModel(std::unique_ptr<detail::WorldData> impl);
  std::unique_ptr<detail::WorldData> impl_;
};

}  // namespace kvp::knowledge
