// Depth-first AND-OR search over knowledge states ("dfs"), and the same
// search under an increasing depth bound ("bfs": iterative deepening, which
// returns a plan whose longest branch has the fewest actions — what a
// breadth-first search over plan depth returns — while keeping memory to the
// states it has proven or refuted).
//
// Soundness of the memo: a state proven unsolvable with r actions to spare
// is unsolvable with fewer; a failure that came from cutting a cycle on the
// current path depends on that path and is not recorded.

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

#include "knowledge/heuristics/relaxed_plan.h"
#include "knowledge/search/search_common.h"

namespace kvp::knowledge {
namespace {

using detail::Connector;
using detail::LimitGuard;
using detail::LimitReached;
using detail::SolutionGraph;

class DepthFirst {
 public:
  // With `guided`, actions are tried in order of the relaxed-plan estimate
  // of their successor, and successors it proves dead are dropped.
  DepthFirst(const GroundTask& task, const SearchLimits& limits, SearchStats& stats, bool guided)
      : task_(task), limits_(limits), stats_(stats), guard_(limits, stats) {
    if (guided) h_ = std::make_unique<RelaxedPlanHeuristic>(task);
  }

  // A plan of at most `bound` actions per branch from `s`, or -1.
  int run(const KState& s, int bound) {
    bound_ = bound;
    on_path_.clear();
    bool path_dependent = false;
    return solve(s, 0, path_dependent);
  }

  const SolutionGraph& graph() const { return graph_; }
  bool hitDepthBound() const { return hit_bound_; }
  void resetDepthFlag() { hit_bound_ = false; }

 private:
  struct Memo {
    int solved = -1;           // solution node
    int failed_with = -1;      // most spare actions with which it was refuted
  };

  const GroundTask& task_;
  const SearchLimits& limits_;
  SearchStats& stats_;
  LimitGuard guard_;
  SolutionGraph graph_;
  std::unordered_map<KState, Memo, KStateHash> memo_;
  std::unordered_set<KState, KStateHash> on_path_;
  std::unique_ptr<RelaxedPlanHeuristic> h_;
  std::size_t memo_bytes_ = 0;
  int bound_ = 0;
  bool hit_bound_ = false;

  int solve(const KState& s, int depth, bool& path_dependent) {
    path_dependent = false;
    if (task_.isGoal(s)) return graph_.done();
    const int spare = bound_ - depth;
    auto it = memo_.find(s);
    if (it != memo_.end()) {
      const Memo& m = it->second;
      if (m.solved >= 0 && graph_[m.solved].depth <= spare) return m.solved;
      if (m.failed_with >= spare) return -1;
    }
    if (on_path_.count(s)) {
      path_dependent = true;
      return -1;
    }
    if (spare <= 0) {
      hit_bound_ = true;
      record(s, it, -1, 0);
      return -1;
    }
    ++stats_.expanded;
    guard_.tick(memo_bytes_ + on_path_.size() * s.bytes());
    std::vector<Connector> options;
    detail::connectors(task_, s, options, stats_, limits_.eager_branching);
    if (h_) order(s, options);
    on_path_.insert(s);
    bool any_path_dependent = false;
    int result = -1;
    for (Connector& c : options) {
      if (!c.is_branch) {
        bool pd = false;
        int sub = solve(c.children[0].second, depth + 1, pd);
        any_path_dependent |= pd;
        if (sub >= 0) {
          result = graph_.action(c.action, sub);
          break;
        }
        continue;
      }
      // A branch: every outcome must be solved; branching costs no action.
      std::vector<std::pair<std::string, int>> on;
      bool ok = true;
      for (auto& [label, child] : c.children) {
        bool pd = false;
        int sub = solve(child, depth, pd);
        any_path_dependent |= pd;
        if (sub < 0) {
          ok = false;
          break;
        }
        on.emplace_back(label, sub);
      }
      if (ok) {
        result = graph_.branch(c.branch, std::move(on));
        break;
      }
    }
    on_path_.erase(s);
    if (result >= 0) {
      record(s, memo_.find(s), result, -1);
    } else if (!any_path_dependent) {
      record(s, memo_.find(s), -1, spare);
    } else {
      path_dependent = true;
    }
    return result;
  }

  // One relaxed plan per expanded state: a state it proves dead has no
  // successors; otherwise the actions of the relaxed plan ("helpful"
  // actions) go first, each group in the static order.
  void order(const KState& s, std::vector<Connector>& options) {
    if (options.size() == 1 && options[0].is_branch) return;
    if (h_->evaluate(s) == RelaxedPlanHeuristic::kDeadEnd) {
      options.clear();
      return;
    }
    std::stable_partition(options.begin(), options.end(),
                          [&](const Connector& c) { return c.is_branch || h_->inRelaxedPlan(c.action); });
  }

  void record(const KState& s, std::unordered_map<KState, Memo, KStateHash>::iterator it, int solved, int failed_with) {
    if (it == memo_.end()) {
      it = memo_.emplace(s, Memo{}).first;
      memo_bytes_ += s.bytes() + sizeof(Memo) + 16;
    }
    if (solved >= 0) it->second.solved = solved;
    if (failed_with >= 0) it->second.failed_with = std::max(it->second.failed_with, failed_with);
  }
};

class DepthFirstPlanner : public Planner {
 public:
  explicit DepthFirstPlanner(bool iterative) : iterative_(iterative) {}

  PlanResult solve(const GroundTask& task, const SearchLimits& limits) override {
    PlanResult r;
    DepthFirst search(task, limits, r.stats, !iterative_);
    auto start = std::chrono::steady_clock::now();
    try {
      if (!task.initialConsistent()) {
        r.status = PlanStatus::kUnsolvable;
      } else if (!iterative_) {
        int root = search.run(task.initial(), limits.max_depth);
        finish(r, task, search, root);
      } else {
        int root = -1;
        for (int bound = 0; bound <= limits.max_depth; ++bound) {
          search.resetDepthFlag();
          root = search.run(task.initial(), bound);
          // Without a cut at the bound, a deeper bound cannot find more.
          if (root >= 0 || !search.hitDepthBound()) break;
        }
        finish(r, task, search, root);
      }
    } catch (const detail::LimitReached& stop) {
      r.status = stop.status;
      r.stats.limit = stop.which;
    }
    r.stats.time_ms = millisSince(start);
    return r;
  }

 private:
  bool iterative_;

  static void finish(PlanResult& r, const GroundTask& task, const DepthFirst& search, int root) {
    if (root >= 0) {
      r.status = PlanStatus::kSolved;
      r.plan = search.graph().toPlan(task, root);
    } else if (search.hitDepthBound()) {
      r.status = PlanStatus::kLimit;
      r.stats.limit = "depth";
    } else {
      r.status = PlanStatus::kUnsolvable;
    }
  }
};

}  // namespace

std::unique_ptr<Planner> makeDepthFirstPlanner(bool iterative) { return std::make_unique<DepthFirstPlanner>(iterative); }

}  // namespace kvp::knowledge
