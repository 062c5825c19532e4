// Depth-first AND-OR search over knowledge states ("dfs"), and the same
// search under an increasing depth bound ("bfs": iterative deepening, which
// returns a plan whose longest branch has the fewest actions — what a
// breadth-first search over plan depth returns — while keeping memory to the
// states it has proven or refuted).
//
// Soundness of the memo: a state proven unsolvable with r actions to spare
// is unsolvable with fewer; a failure that came from cutting a cycle on the
// current path depends on that path and is not recorded.
//
// Shared subplans: the plan of a solved branch outcome is also kept with its
// footprint (task.h), and a later outcome that agrees with it there takes
// the same plan. Knowledge the rest of the plan never looks at (which door
// of a wall already passed was open) then no longer multiplies the plan.
//
// Every state met gets an id once (one hash lookup), and what the search
// knows of it (memo, on the current path) is kept by id. Deepening expands
// the states of each bound again under the next: there the successors of a
// state are kept from its first expansion as the ids of their states, so a
// later bound walks them without generating them again (on the paper's
// bartender scene, 116,287 states expanded 215,350 times).

#include <algorithm>
#include <chrono>
#include <limits>
#include <unordered_map>

#include "knowledge/heuristics/evaluator.h"
#include "knowledge/search/search_common.h"

namespace kvp::knowledge {
namespace {

using detail::Connector;
using detail::LimitGuard;
using detail::LimitReached;
using detail::SolutionGraph;

class DepthFirst {
 public:
  // With an evaluator `h`, actions are tried in order of the estimate of
  // their successor, and successors it proves dead are dropped; without
  // one, in the static order.
  // With `focus`, the goal's conjuncts are worked on one at a time
  // (SearchLimits::focus_goals).
  // With `keep_successors` (deepening: each bound expands the states of the
  // last one again), the successors of an expanded state are kept, as the
  // ids of their states, and walked again without being generated.
  DepthFirst(const GroundTask& task, const SearchLimits& limits, SearchStats& stats, std::unique_ptr<Evaluator> h,
             bool focus = false, bool keep_successors = false)
      : task_(task),
        limits_(limits),
        stats_(stats),
        guard_(limits, stats),
        h_(std::move(h)),
        focus_(focus),
        keep_successors_(keep_successors) {}

  // A plan of at most `bound` actions per branch from `s`, or -1.
  int run(const KState& s, int bound) {
    bound_ = bound;
    for (Info& i : info_) i.on_path = false;
    on_path_count_ = 0;
    Why why;
    int root = solve(s, 0, why);
    hit_bound_ = root < 0 && why.depth_cut;
    return root;
  }

  const SolutionGraph& graph() const { return graph_; }

  // After a failed run: whether the depth bound cut the search (a deeper
  // bound might succeed); otherwise the task is unsolvable.
  bool hitDepthBound() const { return hit_bound_; }

 private:
  static constexpr int kForever = std::numeric_limits<int>::max();

  // What the search knows of a state it has met (by the state's id).
  struct Info {
    int solved = -1;        // solution node
    int failed_with = -1;   // most spare actions with which it was refuted (kForever: a dead end)
    bool on_path = false;   // on the current path (a cycle back to it fails)
    std::int8_t goal = -1;  // kept children: whether it is a goal (-1: not asked yet)
    int edges = -1;         // kept successors: edges_[edges, edges_end), or -1
    int edges_end = -1;
  };
  // A kept connector: an action (one child) or a branch; its children are
  // kids_[first, first + count) as (label, state id).
  struct Edge : detail::Step {
    int first = 0, count = 0;
  };
  // Why a state failed: a cycle on the current path (not recorded), or the
  // depth bound somewhere below (recorded with its spare depth only).
  struct Why {
    bool path_dependent = false;
    bool depth_cut = false;
  };

  const GroundTask& task_;
  const SearchLimits& limits_;
  SearchStats& stats_;
  LimitGuard guard_;
  SolutionGraph graph_;
  // Every state met, once: its id indexes info_ and states_ (the keys of
  // ids_, which stay in place as the map grows).
  std::unordered_map<KState, int, KStateHash> ids_;
  std::vector<const KState*> states_;
  std::vector<Info> info_;
  std::size_t on_path_count_ = 0;
  std::unique_ptr<Evaluator> h_;
  bool focus_ = false;
  std::size_t memo_bytes_ = 0;
  bool keep_successors_ = false;
  std::vector<Edge> edges_;
  std::vector<std::pair<int, int>> kids_;  // (label, state id)
  std::vector<std::string> labels_{""};    // 0: an action's child
  std::unordered_map<std::string, int> label_ids_{{"", 0}};
  // Shared subplans, grouped by footprint.
  struct SharedPlan {
    KState state;
    int node;
  };
  struct SharedGroup {
    Footprint where;
    std::vector<SharedPlan> plans;
  };
  std::vector<SharedGroup> shared_;
  std::unordered_map<std::size_t, std::vector<int>> shared_index_;  // footprint hash -> groups
  std::vector<std::unique_ptr<Footprint>> footprints_;              // per solution node, on demand
  int bound_ = 0;
  bool hit_bound_ = false;

  // The id of `s` (copied or moved in only when it is new).
  template <class State>
  int intern(State&& s) {
    const std::size_t bytes = s.bytes();
    auto [it, fresh] = ids_.try_emplace(std::forward<State>(s), static_cast<int>(states_.size()));
    if (fresh) {
      states_.push_back(&it->first);
      info_.emplace_back();
      memo_bytes_ += bytes + sizeof(Info) + sizeof(void*) + 32;
    }
    return it->second;
  }

  // `outcome`: `s` is an outcome of a branch (where subplans are shared).
  int solve(const KState& s, int depth, Why& why, bool outcome = false) {
    why = Why{};
    if (task_.isGoal(s)) return graph_.done();
    return solveState(intern(s), depth, why, outcome);
  }

  // A kept child: its goal test (once), then solveState.
  int solveKept(int id, int depth, Why& why, bool outcome) {
    why = Why{};
    Info& info = info_[static_cast<std::size_t>(id)];
    if (info.goal < 0) info.goal = task_.isGoal(*states_[static_cast<std::size_t>(id)]) ? 1 : 0;
    if (info.goal == 1) return graph_.done();
    return solveState(id, depth, why, outcome);
  }

  // State `id`, not a goal.
  int solveState(int id, int depth, Why& why, bool outcome) {
    const KState& s = *states_[static_cast<std::size_t>(id)];
    const int spare = bound_ - depth;
    {
      const Info& m = info_[static_cast<std::size_t>(id)];
      if (m.solved >= 0 && graph_[m.solved].depth <= spare) return m.solved;
      if (m.failed_with >= spare) {
        why.depth_cut = m.failed_with != kForever;
        return -1;
      }
    }
    if (outcome) {
      const int found = findShared(s, spare);
      if (found >= 0) {
        ++stats_.shared;
        record(id, found, -1);
        return found;
      }
    }
    if (info_[static_cast<std::size_t>(id)].on_path) {
      why.path_dependent = true;
      return -1;
    }
    if (spare <= 0) {
      why.depth_cut = true;
      record(id, -1, 0);
      return -1;
    }
    ++stats_.expanded;
    guard_.tick(memo_bytes_ + on_path_count_ * s.bytes());
    std::vector<Connector> generated;
    const bool kept = expand(id, generated);
    info_[static_cast<std::size_t>(id)].on_path = true;
    ++on_path_count_;
    Why below;
    int result = -1;
    // An action: its child must be solved with one action less.
    auto tryAction = [&](int action, auto&& solveChild) {
      Why w;
      const int sub = solveChild(w);
      below.path_dependent |= w.path_dependent;
      below.depth_cut |= w.depth_cut;
      if (sub >= 0) result = graph_.action(action, sub);
    };
    // A branch: every outcome must be solved; branching costs no action.
    auto tryBranch = [&](const BranchPoint& b, int n, auto&& labelOf, auto&& solveOutcome) {
      std::vector<std::pair<std::string, int>> on;
      for (int k = 0; k < n; ++k) {
        Why w;
        const int sub = solveOutcome(k, w);
        below.path_dependent |= w.path_dependent;
        below.depth_cut |= w.depth_cut;
        if (sub < 0) return;
        on.emplace_back(labelOf(k), sub);
      }
      result = graph_.branch(b, std::move(on));
    };
    if (kept) {
      // By index: expansions below add to edges_ and kids_.
      const int end = info_[static_cast<std::size_t>(id)].edges_end;
      for (int e = info_[static_cast<std::size_t>(id)].edges; e < end && result < 0; ++e) {
        const Edge edge = edges_[static_cast<std::size_t>(e)];
        auto kid = [&](int k) { return kids_[static_cast<std::size_t>(edge.first + k)]; };
        if (!edge.is_branch) {
          tryAction(edge.action, [&](Why& w) { return solveKept(kid(0).second, depth + 1, w, false); });
        } else {
          tryBranch(
              edge.branch, edge.count, [&](int k) { return labels_[static_cast<std::size_t>(kid(k).first)]; },
              [&](int k, Why& w) { return solveKept(kid(k).second, depth, w, true); });
        }
      }
    } else {
      for (const Connector& c : generated) {
        if (result >= 0) break;
        if (!c.is_branch) {
          tryAction(c.action, [&](Why& w) { return solve(c.children[0].second, depth + 1, w); });
        } else {
          tryBranch(
              c.branch, static_cast<int>(c.children.size()), [&](int k) { return c.children[k].first; },
              [&](int k, Why& w) { return solve(c.children[k].second, depth, w, true); });
        }
      }
    }
    info_[static_cast<std::size_t>(id)].on_path = false;
    --on_path_count_;
    if (result >= 0) {
      record(id, result, -1);
      if (outcome) share(s, result);
      return result;
    }
    why = below;
    if (!below.path_dependent) record(id, -1, below.depth_cut ? spare : kForever);
    return result;
  }

  // The ways on from state `id`: kept edges (true), or generated into
  // `out` (false). With keep_successors, a state expanded for the first
  // time keeps them while the memory a quarter of the limit allows.
  bool expand(int id, std::vector<Connector>& out) {
    if (info_[static_cast<std::size_t>(id)].edges >= 0) return true;
    const KState& s = *states_[static_cast<std::size_t>(id)];
    detail::connectors(task_, s, out, stats_, limits_.eager_branching, focus_);
    if (h_) order(s, out);
    if (!keep_successors_ || memo_bytes_ > limits_.max_memory_bytes / 4) return false;
    std::vector<Edge> edges;
    const std::size_t kids_before = kids_.size();
    for (Connector& c : out) {
      Edge e;
      static_cast<detail::Step&>(e) = detail::Step::of(c);
      e.first = static_cast<int>(kids_.size());
      e.count = static_cast<int>(c.children.size());
      for (auto& [label, child] : c.children) kids_.emplace_back(labelId(label), intern(std::move(child)));
      edges.push_back(e);
    }
    Info& info = info_[static_cast<std::size_t>(id)];
    info.edges = static_cast<int>(edges_.size());
    edges_.insert(edges_.end(), edges.begin(), edges.end());
    info.edges_end = static_cast<int>(edges_.size());
    memo_bytes_ += edges.size() * sizeof(Edge) + (kids_.size() - kids_before) * sizeof(kids_[0]);
    return true;
  }

  int labelId(const std::string& label) {
    if (label.empty()) return 0;  // an action's child
    auto [it, fresh] = label_ids_.emplace(label, static_cast<int>(labels_.size()));
    if (fresh) labels_.push_back(label);
    return it->second;
  }

  // The relaxed plan of the expanded state: a state it proves dead has no
  // successors; otherwise the actions of the relaxed plan ("helpful"
  // actions) go first, ordered by their successors' estimates, then the
  // others in the static order.
  void order(const KState& s, std::vector<Connector>& options) {
    if (options.size() == 1 && options[0].is_branch) return;
    if (h_->evaluate(s) == Evaluator::kDeadEnd) {
      options.clear();
      return;
    }
    auto helpful_end = std::stable_partition(
        options.begin(), options.end(), [&](const Connector& c) { return c.is_branch || h_->preferred(c.action); });
    std::size_t helpful = static_cast<std::size_t>(helpful_end - options.begin());
    if (focus_) {
      // Working on one conjunct, the helpful actions stay in the order of
      // their relevance to it, and the first whose successor the estimate
      // calls closer goes first: one or two evaluations an expansion rather
      // than one a helpful action (the focused order is already close).
      const int here = h_->evaluate(s);
      for (std::size_t i = 0; i < helpful; ++i) {
        if (options[i].is_branch) break;
        const int h = h_->evaluate(options[i].children[0].second);
        if (h < here) {
          std::rotate(options.begin(), options.begin() + static_cast<long>(i),
                      options.begin() + static_cast<long>(i) + 1);
          break;
        }
      }
      return;
    }
    // Helpful actions by their successor's estimate (dead successors dropped).
    std::vector<std::pair<int, std::size_t>> keyed;
    for (std::size_t i = 0; i < helpful; ++i) {
      keyed.emplace_back(options[i].is_branch ? 0 : h_->evaluate(options[i].children[0].second), i);
    }
    std::stable_sort(keyed.begin(), keyed.end());
    std::vector<Connector> sorted;
    sorted.reserve(options.size());
    for (const auto& [h, i] : keyed) {
      if (h != Evaluator::kDeadEnd) sorted.push_back(std::move(options[i]));
    }
    for (std::size_t i = helpful; i < options.size(); ++i) sorted.push_back(std::move(options[i]));
    options = std::move(sorted);
  }

  const Footprint& footprintOf(int node) {
    if (footprints_.size() <= static_cast<std::size_t>(node)) footprints_.resize(static_cast<std::size_t>(node) + 1);
    if (footprints_[node]) return *footprints_[node];
    Footprint f = task_.emptyFootprint();
    const detail::SolutionNode& n = graph_[node];
    switch (n.kind) {
      case detail::SolutionNode::Kind::kDone: task_.touchGoal(f); break;
      case detail::SolutionNode::Kind::kAction:
        task_.touch(task_.actions()[n.action], f);
        f.unite(footprintOf(n.next));
        break;
      case detail::SolutionNode::Kind::kBranch:
        task_.touch(n.branch, f);
        for (const auto& [label, child] : n.on) f.unite(footprintOf(child));
        break;
    }
    footprints_[node] = std::make_unique<Footprint>(std::move(f));
    memo_bytes_ += sizeof(Footprint) + 8 * (footprints_[node]->atoms.size() + footprints_[node]->fns.size());
    return *footprints_[node];
  }

  int findShared(const KState& s, int spare) const {
    for (const SharedGroup& g : shared_) {
      for (const SharedPlan& p : g.plans) {
        if (graph_[p.node].depth <= spare && task_.agreeOn(s, p.state, g.where)) return p.node;
      }
    }
    return -1;
  }

  void share(const KState& s, int node) {
    const Footprint f = task_.close(footprintOf(node));
    std::vector<int>& candidates = shared_index_[f.hash()];
    int group = -1;
    for (int g : candidates) {
      if (shared_[g].where == f) group = g;
    }
    if (group < 0) {
      group = static_cast<int>(shared_.size());
      shared_.push_back({f, {}});
      candidates.push_back(group);
    }
    shared_[group].plans.push_back({s, node});
    memo_bytes_ += s.bytes() + sizeof(SharedPlan);
  }

  void record(int id, int solved, int failed_with) {
    Info& m = info_[static_cast<std::size_t>(id)];
    if (solved >= 0) m.solved = solved;
    if (failed_with >= 0) m.failed_with = std::max(m.failed_with, failed_with);
  }
};

class DepthFirstPlanner : public Planner {
 public:
  // Most expansions of the focused dfs before the whole goal is searched.
  static constexpr std::int64_t kFocusedNodes = 5'000;

  DepthFirstPlanner(bool iterative, EvaluatorFactory evaluator)
      : iterative_(iterative), evaluator_(std::move(evaluator)) {}

  PlanResult solve(const GroundTask& task, const SearchLimits& limits) override {
    return detail::runSearch(task, [&](PlanResult& r) {
      const auto start = std::chrono::steady_clock::now();
      if (!iterative_ && limits.focus_goals && task.canFocus()) {
        // One conjunct at a time first, with at most half the nodes
        // (kFocusedNodes: where the focus works it needs few, and where it
        // does not it should give up early) and half the time; without a
        // plan so, the whole goal with the rest.
        SearchLimits focus = limits;
        focus.max_nodes = std::max<std::int64_t>(1, std::min(limits.max_nodes / 2, kFocusedNodes));
        if (limits.timeout_ms > 0) focus.timeout_ms = std::max<std::int64_t>(1, limits.timeout_ms / 2);
        try {
          DepthFirst focused(task, focus, r.stats, evaluator_(task), true);
          const int root = focused.run(task.initial(), limits.max_depth);
          if (root >= 0) {
            finish(r, task, focused, root);
            return;
          }
        } catch (const detail::LimitReached& stop) {
          if (stop.status == PlanStatus::kCancelled) throw;
        }
      }
      // What is left of the time (the guard of each search starts its own clock).
      SearchLimits rest = limits;
      if (limits.timeout_ms > 0) {
        const auto used =
            std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start);
        rest.timeout_ms = std::max<std::int64_t>(1, limits.timeout_ms - used.count());
      }
      DepthFirst search(task, rest, r.stats, iterative_ ? nullptr : evaluator_(task), false, iterative_);
      if (!iterative_) {
        finish(r, task, search, search.run(task.initial(), limits.max_depth));
        return;
      }
      // A guided depth-first probe first: it proves unsolvability (which
      // deepening alone cannot, where cycles leave long acyclic paths) and
      // bounds the depth to deepen to.
      DepthFirst probe(task, rest, r.stats, evaluator_(task));
      const int found = probe.run(task.initial(), limits.max_depth);
      if (found < 0) {
        finish(r, task, probe, found);
        return;
      }
      const int upper = probe.graph()[found].depth;
      int root = -1;
      for (int bound = 0; bound <= upper; ++bound) {
        root = search.run(task.initial(), bound);
        if (root >= 0 || !search.hitDepthBound()) break;
      }
      // Deepening to the probe's depth always succeeds; should it not, the
      // probe's plan is still a valid answer.
      if (root >= 0) {
        finish(r, task, search, root);
      } else {
        finish(r, task, probe, found);
      }
    });
  }

 private:
  bool iterative_;
  EvaluatorFactory evaluator_;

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

std::unique_ptr<Planner> detail::makeDepthFirstPlanner(bool iterative, EvaluatorFactory evaluator) {
  return std::make_unique<DepthFirstPlanner>(iterative, std::move(evaluator));
}

}  // namespace kvp::knowledge
