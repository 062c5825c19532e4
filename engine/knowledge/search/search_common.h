#pragma once
// Pieces the search implementations share: limit checks, the graph of
// solved subplans and its conversion to a Plan, successor generation.

#include <chrono>
#include <unordered_map>
#include <vector>

#include "knowledge/heuristics/evaluator.h"
#include "knowledge/search/search.h"

namespace kvp::knowledge::detail {

// The searches, made by makePlanner (search.cpp): dfs (iterative false) or
// bfs (iterative true, with a guided dfs probe first); best-first (AO*).
std::unique_ptr<Planner> makeDepthFirstPlanner(bool iterative, EvaluatorFactory evaluator);
std::unique_ptr<Planner> makeBestFirstPlanner(EvaluatorFactory evaluator);

// Thrown inside a search when a limit is hit; caught by the search's entry point.
struct LimitReached {
  PlanStatus status;
  std::string which;
};

class LimitGuard {
 public:
  LimitGuard(const SearchLimits& limits, SearchStats& stats)
      : limits_(limits), stats_(stats), start_(std::chrono::steady_clock::now()) {}

  // Call once per expansion.
  void tick(std::size_t memory_bytes) {
    stats_.peak_memory_bytes = std::max(stats_.peak_memory_bytes, memory_bytes);
    if (stats_.expanded >= limits_.max_nodes) throw LimitReached{PlanStatus::kLimit, "nodes"};
    if (memory_bytes > limits_.max_memory_bytes) throw LimitReached{PlanStatus::kLimit, "memory"};
    if ((++ticks_ & 3) == 0) {  // often: one expansion can take tens of milliseconds (wumpus25)
      if (limits_.cancel && limits_.cancel->load(std::memory_order_relaxed)) {
        throw LimitReached{PlanStatus::kCancelled, "cancelled"};
      }
      if (limits_.timeout_ms > 0 && elapsedMs() > static_cast<double>(limits_.timeout_ms)) {
        throw LimitReached{PlanStatus::kLimit, "time"};
      }
    }
  }
  double elapsedMs() const { return millisSince(start_); }

 private:
  const SearchLimits& limits_;
  SearchStats& stats_;
  std::chrono::steady_clock::time_point start_;
  std::uint64_t ticks_ = 0;
};

// Runs body(result) as the whole of a search: unsolvable at once when the
// initial knowledge is inconsistent; a limit reached ends it with its status
// (LimitReached); the time taken goes to stats.time_ms.
template <class Body>
PlanResult runSearch(const GroundTask& task, Body&& body) {
  PlanResult r;
  const auto start = std::chrono::steady_clock::now();
  try {
    if (!task.initialConsistent()) {
      r.status = PlanStatus::kUnsolvable;
    } else {
      body(r);
    }
  } catch (const LimitReached& stop) {
    r.status = stop.status;
    r.stats.limit = stop.which;
  }
  r.stats.time_ms = millisSince(start);
  return r;
}

// A solved subplan: a leaf, an action then a subplan, or a branch.
struct SolutionNode {
  enum class Kind { kDone, kAction, kBranch } kind = Kind::kDone;
  int action = -1;  // ground action index
  int next = -1;
  BranchPoint branch;
  std::vector<std::pair<std::string, int>> on;
  int depth = 0;  // most actions on one path below
};

class SolutionGraph {
 public:
  int done() {
    if (done_ < 0) {
      done_ = static_cast<int>(nodes_.size());
      nodes_.push_back({});
    }
    return done_;
  }
  int action(int a, int next) {
    SolutionNode n;
    n.kind = SolutionNode::Kind::kAction;
    n.action = a;
    n.next = next;
    n.depth = nodes_[next].depth + 1;
    nodes_.push_back(std::move(n));
    return static_cast<int>(nodes_.size()) - 1;
  }
  int branch(const BranchPoint& b, std::vector<std::pair<std::string, int>> on) {
    SolutionNode n;
    n.kind = SolutionNode::Kind::kBranch;
    n.branch = b;
    for (const auto& [label, child] : on) n.depth = std::max(n.depth, nodes_[child].depth);
    n.on = std::move(on);
    nodes_.push_back(std::move(n));
    return static_cast<int>(nodes_.size()) - 1;
  }
  const SolutionNode& operator[](int i) const { return nodes_[i]; }

  // The plan below `root`, with only the nodes it reaches.
  Plan toPlan(const GroundTask& task, int root) const;

 private:
  std::vector<SolutionNode> nodes_;
  int done_ = -1;
};

// One way to continue from a state: an action (one successor) or a branch
// (one successor per consistent outcome).
struct Connector {
  bool is_branch = false;
  int action = -1;
  BranchPoint branch;
  int priority = 0;
  std::vector<std::pair<std::string, KState>> children;  // label "" for an action
};

// What a connector does, without its successors (searches that keep their
// graph keep this with the successors' ids).
struct Step {
  bool is_branch = false;
  int action = -1;
  BranchPoint branch;
  static Step of(const Connector& c) { return {c.is_branch, c.action, c.branch}; }
};

// The applicable actions and branch points of `s` whose facts are relevant
// to the goal, each with its successor state(s), ordered by relevance
// (ties: branches first, then action index). Successors equal to `s` and
// inconsistent ones are dropped. Counts generated states into `stats`.
// With `eager_branching`, a state with a relevant branch point gets only the
// first such branch. With `focus` (and a task that can focus), relevance is
// that of the first goal conjunct `s` does not satisfy.
void connectors(const GroundTask& task, const KState& s, std::vector<Connector>& out, SearchStats& stats,
                bool eager_branching, bool focus = false);

}  // namespace kvp::knowledge::detail
