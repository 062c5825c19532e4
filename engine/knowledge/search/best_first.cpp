// Best-first AND-OR search ("best"), AO*-style: keeps the explored part of
// the knowledge-state graph, marks at every state the connector (action or
// branch) of least estimated cost, expands a tip of the marked partial plan,
// and revises costs back up to the root. Estimates come from the
// knowledge-level relaxed-plan heuristic; its dead ends are pruned.
//
// Cost of a state: 0 at the goal; for an action its cost (1, or
// SearchLimits::costs) + cost(successor); for a branch the largest cost of
// its outcomes (the plan's depth, or its costliest branch); capped at the
// depth limit (times the costliest action seen), beyond which a state
// counts as unsolvable. Estimates are relaxed-plan lengths times the least
// action cost.

#include <algorithm>
#include <cmath>
#include <deque>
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

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Edge : detail::Step {
  std::vector<std::pair<std::string, int>> children;  // label, node
  double cost = 1;                                    // an action's own cost
};

struct Node {
  KState state;
  double cost = 0;
  bool expanded = false;
  bool solved = false;
  int best = -1;  // marked edge
  std::vector<Edge> edges;
  std::vector<int> parents;
};

class AoStar {
 public:
  AoStar(const GroundTask& task, const SearchLimits& limits, SearchStats& stats, std::unique_ptr<Evaluator> h)
      : task_(task),
        limits_(limits),
        stats_(stats),
        guard_(limits, stats),
        h_(std::move(h)),
        unit_(limits.costs ? std::max(0.0, limits.costs->least) : 1.0),
        learn_unit_(limits.costs && limits.costs->of && !(limits.costs->least > 0)) {}

  PlanStatus run(Plan& plan) {
    int root = node(task_.initial());
    while (!nodes_[root].solved) {
      if (nodes_[root].cost >= kInf) return capped_ ? complete(plan) : PlanStatus::kUnsolvable;
      int tip = findTip(root);
      if (tip < 0) return complete(plan);  // only cycles remain under the marks
      expand(tip);
      revise(tip);
    }
    SolutionGraph graph;
    std::unordered_map<int, int> out;
    const int top = extract(root, graph, out);
    if (graph[top].depth > limits_.max_depth) {  // with costs, the cap is on cost, not on actions
      stats_.limit = "depth";
      return PlanStatus::kLimit;
    }
    plan = graph.toPlan(task_, top);
    return PlanStatus::kSolved;
  }

 private:
  const GroundTask& task_;
  const SearchLimits& limits_;
  SearchStats& stats_;
  LimitGuard guard_;
  std::unique_ptr<Evaluator> h_;
  std::vector<Node> nodes_;
  std::unordered_map<KState, int, KStateHash> index_;
  std::size_t bytes_ = 0;
  bool capped_ = false;   // some cost was cut at the depth limit
  double unit_;           // what one action of the estimate costs
  bool learn_unit_;       // unit_ from the first expansion's cheapest action
  double costliest_ = 1;  // the largest action cost seen

  // The marked partial plans ran out: costs climbed past the depth limit
  // (around cycles, typically) or only cycles remain. Decide exactly on the
  // whole reachable graph: expand every open state, then take the least fixed
  // point of "some connector has all outcomes solvable", ranking states by
  // the round they became solvable. A solvable root yields a plan along
  // strictly decreasing ranks (so it is acyclic); if its depth exceeds the
  // limit, that is a depth limit; an unsolvable root means no plan exists.
  PlanStatus complete(Plan& plan) {
    while (true) {
      std::vector<int> open;
      std::vector<char> reach(nodes_.size(), 0);
      std::deque<int> queue{0};
      reach[0] = 1;
      while (!queue.empty()) {
        int at = queue.front();
        queue.pop_front();
        const Node& n = nodes_[at];
        if (!n.expanded && n.cost < kInf) open.push_back(at);
        for (const Edge& e : n.edges) {
          for (const auto& [label, child] : e.children) {
            if (!reach[child]) {
              reach[child] = 1;
              queue.push_back(child);
            }
          }
        }
      }
      if (open.empty()) break;
      for (int id : open) expand(id);
    }
    const int count = static_cast<int>(nodes_.size());
    std::vector<int> rank(count, -1), via(count, -1);
    for (int i = 0; i < count; ++i) {
      if (task_.isGoal(nodes_[i].state)) rank[i] = 0;
    }
    for (int round = 1;; ++round) {
      bool changed = false;
      for (int i = 0; i < count; ++i) {
        if (rank[i] >= 0) continue;
        const auto& edges = nodes_[i].edges;
        for (int e = 0; e < static_cast<int>(edges.size()); ++e) {
          bool all = true;
          for (const auto& [label, child] : edges[e].children) all = all && rank[child] >= 0 && rank[child] < round;
          if (all) {
            rank[i] = round;
            via[i] = e;
            changed = true;
            break;
          }
        }
      }
      if (!changed) break;
    }
    if (rank[0] < 0) return PlanStatus::kUnsolvable;
    for (int i = 0; i < count; ++i) {
      if (via[i] >= 0) nodes_[i].best = via[i];
    }
    SolutionGraph graph;
    std::unordered_map<int, int> out;
    int root = extract(0, graph, out);
    if (graph[root].depth > limits_.max_depth) {
      stats_.limit = "depth";
      return PlanStatus::kLimit;
    }
    plan = graph.toPlan(task_, root);
    return PlanStatus::kSolved;
  }

  int node(const KState& s) {
    auto it = index_.find(s);
    if (it != index_.end()) return it->second;
    Node n;
    n.state = s;
    if (task_.isGoal(s)) {
      n.solved = true;
      n.expanded = true;
      n.cost = 0;
    } else {
      const int h = h_->evaluate(s);
      n.cost = h >= limits_.max_depth ? kInf : h * unit_;
    }
    int id = static_cast<int>(nodes_.size());
    bytes_ += s.bytes() * 2 + sizeof(Node) + 32;
    nodes_.push_back(std::move(n));
    index_.emplace(s, id);
    return id;
  }

  // Follows marked edges from the root to an unexpanded, unsolved state.
  // At a branch, descends into the unsolved outcome of largest cost.
  int findTip(int root) {
    std::vector<char> seen(nodes_.size(), 0);
    int at = root;
    while (true) {
      if (seen[at]) return fallbackTip(root);
      seen[at] = 1;
      Node& n = nodes_[at];
      if (!n.expanded) return at;
      if (n.best < 0) return fallbackTip(root);
      const Edge& e = n.edges[n.best];
      int pick = -1;
      double worst = -1;
      for (const auto& [label, child] : e.children) {
        const Node& c = nodes_[child];
        if (c.solved) continue;
        if (c.cost > worst) worst = c.cost, pick = child;
      }
      if (pick < 0) return fallbackTip(root);
      at = pick;
    }
  }

  // When the marks run into a cycle: any unexpanded state reachable through
  // marked edges (breadth-first), else none.
  int fallbackTip(int root) {
    std::vector<char> seen(nodes_.size(), 0);
    std::deque<int> queue{root};
    seen[root] = 1;
    while (!queue.empty()) {
      int at = queue.front();
      queue.pop_front();
      const Node& n = nodes_[at];
      if (n.solved) continue;
      if (!n.expanded) return at;
      if (n.best < 0) continue;
      for (const auto& [label, child] : n.edges[n.best].children) {
        if (!seen[child]) {
          seen[child] = 1;
          queue.push_back(child);
        }
      }
    }
    return -1;
  }

  void expand(int id) {
    ++stats_.expanded;
    guard_.tick(bytes_);
    std::vector<Connector> options;
    KState s = nodes_[id].state;
    detail::connectors(task_, s, options, stats_, limits_.eager_branching);
    std::vector<Edge> edges;
    std::vector<double> costs(options.size(), 1.0);
    if (limits_.costs && limits_.costs->of) {
      for (std::size_t i = 0; i < options.size(); ++i) {
        if (options[i].is_branch) continue;
        const GroundAction& a = task_.actions()[static_cast<std::size_t>(options[i].action)];
        costs[i] = std::max(0.0, limits_.costs->of(task_, a, s));
        if (!std::isfinite(costs[i])) {
          costs[i] = kInf;  // never taken
          continue;
        }
        costliest_ = std::max(costliest_, costs[i]);
        if (learn_unit_ && costs[i] > 0 && (unit_ <= 0 || costs[i] < unit_)) unit_ = costs[i];
      }
      learn_unit_ = learn_unit_ && !(unit_ > 0);  // until an action that costs something
    }
    for (std::size_t i = 0; i < options.size(); ++i) {
      Connector& c = options[i];
      Edge e;
      static_cast<detail::Step&>(e) = detail::Step::of(c);
      if (!e.is_branch) e.cost = costs[i];
      for (auto& [label, child] : c.children) {
        int cid = node(child);
        e.children.emplace_back(label, cid);
      }
      edges.push_back(std::move(e));
    }
    Node& n = nodes_[id];
    n.expanded = true;
    n.edges = std::move(edges);
    for (const Edge& e : n.edges) {
      for (const auto& [label, child] : e.children) {
        auto& ps = nodes_[child].parents;
        if (std::find(ps.begin(), ps.end(), id) == ps.end()) ps.push_back(id);
      }
    }
  }

  double edgeCost(const Edge& e) const {
    if (!e.is_branch) {
      const double c = nodes_[e.children[0].second].cost;
      // With costs, each action also costs a thousandth of the estimate's
      // unit, so that costs climb around a cycle of free actions.
      return c >= kInf ? kInf : c + e.cost + (limits_.costs ? 1e-3 * (unit_ > 0 ? unit_ : 1.0) : 0.0);
    }
    double worst = 0;
    for (const auto& [label, child] : e.children) worst = std::max(worst, nodes_[child].cost);
    return worst;
  }

  bool edgeSolved(const Edge& e) const {
    for (const auto& [label, child] : e.children) {
      if (!nodes_[child].solved) return false;
    }
    return true;
  }

  // Recomputes cost, mark and solved label from `start` up through parents.
  void revise(int start) {
    std::deque<int> queue{start};
    std::vector<char> queued(nodes_.size(), 0);
    queued[start] = 1;
    for (std::uint64_t round = 1; !queue.empty(); ++round) {
      if ((round & 1023) == 0) guard_.tick(bytes_);  // costs can climb a cycle in many small steps
      int id = queue.front();
      queue.pop_front();
      queued[id] = 0;
      Node& n = nodes_[id];
      if (n.solved && id != start) continue;  // solved states keep their plan
      int best = -1;
      double best_cost = kInf;
      for (int i = 0; i < static_cast<int>(n.edges.size()); ++i) {
        const double c = edgeCost(n.edges[i]);
        if (c < best_cost) best_cost = c, best = i;
      }
      if (best_cost != kInf && best_cost > limits_.max_depth * (limits_.costs ? costliest_ : 1.0)) {
        best_cost = kInf;
        capped_ = true;
      }
      bool solved = best >= 0 && best_cost < kInf && edgeSolved(n.edges[best]);
      // Prefer a solved edge among those of least cost (deterministic: lowest index).
      if (!solved && best >= 0) {
        for (int i = 0; i < static_cast<int>(n.edges.size()); ++i) {
          if (edgeCost(n.edges[i]) == best_cost && edgeSolved(n.edges[i]) && best_cost < kInf) {
            best = i;
            solved = true;
            break;
          }
        }
      }
      bool changed = n.cost != best_cost || n.best != best || n.solved != solved;
      n.cost = best_cost;
      n.best = best;
      n.solved = solved;
      if (!changed && id != start) continue;
      for (int p : n.parents) {
        if (!queued[p] && !nodes_[p].solved) {
          queued[p] = 1;
          queue.push_back(p);
        }
      }
    }
  }

  int extract(int id, SolutionGraph& graph, std::unordered_map<int, int>& out) {
    auto it = out.find(id);
    if (it != out.end()) return it->second;
    const Node& n = nodes_[id];
    int result;
    if (task_.isGoal(n.state)) {
      result = graph.done();
    } else {
      const Edge& e = n.edges[n.best];
      if (!e.is_branch) {
        result = graph.action(e.action, extract(e.children[0].second, graph, out));
      } else {
        std::vector<std::pair<std::string, int>> on;
        for (const auto& [label, child] : e.children) on.emplace_back(label, extract(child, graph, out));
        result = graph.branch(e.branch, std::move(on));
      }
    }
    out[id] = result;
    return result;
  }
};

class BestFirstPlanner : public Planner {
 public:
  explicit BestFirstPlanner(EvaluatorFactory evaluator) : evaluator_(std::move(evaluator)) {}

  PlanResult solve(const GroundTask& task, const SearchLimits& limits) override {
    return detail::runSearch(task, [&](PlanResult& r) {
      AoStar search(task, limits, r.stats, evaluator_(task));
      r.status = search.run(r.plan);
    });
  }

 private:
  EvaluatorFactory evaluator_;
};

}  // namespace

std::unique_ptr<Planner> detail::makeBestFirstPlanner(EvaluatorFactory evaluator) {
  return std::make_unique<BestFirstPlanner>(std::move(evaluator));
}

}  // namespace kvp::knowledge
