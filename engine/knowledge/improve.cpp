// Plan improvement (improve.h). The plan is read into ground actions and
// replayed from the initial state; every node keeps the states the plan
// reaches it with (`entries`), each a state the subplan below is valid
// from, with the states below it recorded too. Taking out action X
// redirects X's predecessors to X.next, which must then be valid from every
// entry of X; taking out X and a later Y on one stretch (nodes between with
// one predecessor each) needs the stretch between applicable and Y.next
// valid. A check that passes leaves what it replayed among the entries
// (valid, with what follows); a kept change replays the plan again, since
// the entries above it described the old plan.

#include "knowledge/improve.h"

#include <algorithm>
#include <chrono>
#include <set>
#include <tuple>

#include "core/error.h"
#include "core/timing.h"
#include "knowledge/reorder.h"
#include "knowledge/validate.h"

namespace kvp::knowledge {

namespace {

struct Stop {};  // a limit reached: keep what was improved

class Improver {
 public:
  Improver(const GroundTask& task, const Plan& plan, const ImproveOptions& options)
      : task_(task), plan_(plan), options_(options), start_(std::chrono::steady_clock::now()) {}

  Plan run(ImproveStats& stats) {
    if (!read()) return plan_;
    try {
      computeFootprints();
      if (!validFrom(root_, task_.initial())) return plan_;  // not a valid plan: nothing to improve on
      removeAll(stats);
      if (options_.reorder && reorderAll(stats)) removeAll(stats);
    } catch (const Stop&) {
      stats.complete = false;
    }
    return write();
  }

 private:
  struct Node {
    int source = -1;  // the node of the plan read whose action or branch this is
    PlanNode::Kind kind = PlanNode::Kind::kDone;
    GroundAction action;
    BranchPoint branch;
    int next = -1;
    std::vector<std::pair<std::string, int>> on;
    std::vector<KState> entries;
    Footprint footprint;  // of the subplan here, closed (GroundTask::close)
  };

  const GroundTask& task_;
  const Plan& plan_;
  const ImproveOptions& options_;
  std::chrono::steady_clock::time_point start_;
  std::vector<Node> nodes_;
  std::vector<std::vector<int>> preds_;  // per node: the nodes with an edge into it (with repeats)
  std::vector<char> removed_;
  int root_ = -1;
  std::int64_t replayed_ = 0;
  std::set<std::pair<int, int>> reorder_tried_;  // (sensing node, the node before it) looked at

  bool read() {
    nodes_.resize(plan_.nodes.size());
    removed_.assign(plan_.nodes.size(), 0);
    for (std::size_t i = 0; i < plan_.nodes.size(); ++i) {
      const PlanNode& p = plan_.nodes[i];
      ResolvedNode r = resolveNode(task_, p);
      if (!r.ok) return false;
      Node& n = nodes_[i];
      n.source = static_cast<int>(i);
      n.kind = p.kind;
      n.action = std::move(r.action);
      n.branch = r.branch;
      n.next = p.next;
      n.on = p.on;
    }
    root_ = plan_.root;
    return root_ >= 0;
  }

  void checkLimits() {
    if (++replayed_ > options_.max_replayed) throw Stop{};
    if ((replayed_ & 255) == 0) {
      if (options_.cancel && options_.cancel->load(std::memory_order_relaxed)) throw Stop{};
      if (options_.timeout_ms > 0 && millisSince(start_) > static_cast<double>(options_.timeout_ms)) throw Stop{};
    }
  }

  // After a change: the entries again from the initial state, so that each
  // is a state the plan reaches the node with now (a change leaves states
  // recorded above it whose way down it no longer takes).
  void replayAll() {
    computeFootprints();
    for (Node& n : nodes_) n.entries.clear();
    const bool valid = validFrom(root_, task_.initial());
    KVP_ASSERT(valid, "an improvement keeps the plan valid");
  }

  // Whether the subplan at i is known valid from a state that agrees with
  // `s` on its footprint (so it runs alike from `s`). The footprint of a
  // subplan with actions taken out is part of the old one's, so states
  // alike for the old subplan are alike for the new.
  bool entered(int i, const KState& s) const {
    const Node& n = nodes_[i];
    for (const KState& e : n.entries) {
      if (e == s || task_.agreeOn(s, e, n.footprint)) return true;
    }
    return false;
  }

  // The closed footprint of every reachable subplan, children first.
  void computeFootprints() {
    const std::vector<int> parents_first = order();
    std::vector<Footprint> open(nodes_.size());
    for (auto it = parents_first.rbegin(); it != parents_first.rend(); ++it) {
      const int i = *it;
      Node& n = nodes_[i];
      Footprint f = task_.emptyFootprint();
      switch (n.kind) {
        case PlanNode::Kind::kDone: task_.touchGoal(f); break;
        case PlanNode::Kind::kAction:
          task_.touch(n.action, f);
          f.unite(open[static_cast<std::size_t>(n.next)]);
          break;
        case PlanNode::Kind::kBranch:
          task_.touch(n.branch, f);
          for (const auto& [label, child] : n.on) f.unite(open[static_cast<std::size_t>(child)]);
          break;
      }
      n.footprint = task_.close(f);
      open[static_cast<std::size_t>(i)] = std::move(f);
    }
  }

  // Whether the subplan at node i is valid from `s`; every state it passes
  // through joins that node's entries (only when the whole is valid).
  bool validFrom(int i, const KState& s) {
    std::vector<std::pair<int, KState>> seen;
    KState state = s;
    int cur = i;
    while (true) {
      checkLimits();
      if (entered(cur, state)) break;
      const Node& n = nodes_[cur];
      seen.emplace_back(cur, state);
      if (n.kind == PlanNode::Kind::kDone) {
        if (!task_.isGoal(state)) return false;
        break;
      }
      if (n.kind == PlanNode::Kind::kAction) {
        KState next;
        if (!task_.applicable(n.action, state) || !task_.apply(n.action, state, next)) return false;
        state = std::move(next);
        cur = n.next;
        continue;
      }
      if (!branchValid(n, state)) return false;
      break;
    }
    for (auto& [node, st] : seen) nodes_[node].entries.push_back(std::move(st));
    return true;
  }

  // A branch's outcomes from `s`, each valid below (as validatePlan checks them).
  bool branchValid(const Node& n, const KState& s) {
    const BranchPoint& b = n.branch;
    std::vector<std::pair<std::string, KState>> outcomes;
    const bool known = b.on_value ? task_.value(s, b.id) >= 0 : (task_.knownTrue(s, b.id) || task_.knownFalse(s, b.id));
    const bool sensed = b.on_value ? task_.valueKnownWhether(s, b.id) : task_.knownWhether(s, b.id);
    if (!known && !sensed) return false;
    if (known) {
      outcomes.emplace_back(
          b.on_value ? task_.constantName(task_.value(s, b.id)) : (task_.knownTrue(s, b.id) ? "true" : "false"), s);
    } else {
      task_.branchOutcomes(s, b, outcomes);
      if (outcomes.empty()) return false;
    }
    for (auto& [label, child] : outcomes) {
      int target = -1;
      for (const auto& [l, c] : n.on) {
        if (l == label) target = c;
      }
      if (target < 0 || !validFrom(target, child)) return false;
    }
    return true;
  }

  // The nodes node i leads to, in order.
  std::vector<int> successors(int i) const {
    std::vector<int> out;
    if (nodes_[i].kind == PlanNode::Kind::kAction) out.push_back(nodes_[i].next);
    for (const auto& [label, child] : nodes_[i].on) out.push_back(child);
    return out;
  }

  // Reachable nodes, parents before children; preds_ of the reachable part.
  std::vector<int> order() {
    preds_.assign(nodes_.size(), {});
    std::vector<int> post;
    std::vector<char> state(nodes_.size(), 0);
    std::vector<std::pair<int, std::size_t>> stack{{root_, 0}};
    state[static_cast<std::size_t>(root_)] = 1;
    while (!stack.empty()) {
      auto& [i, k] = stack.back();
      const std::vector<int> out = successors(i);
      if (k == out.size()) {
        post.push_back(i);
        stack.pop_back();
        continue;
      }
      const int j = out[k++];
      preds_[static_cast<std::size_t>(j)].push_back(i);
      if (!state[static_cast<std::size_t>(j)]) {
        state[static_cast<std::size_t>(j)] = 1;
        stack.emplace_back(j, 0);
      }
    }
    return std::vector<int>(post.rbegin(), post.rend());
  }

  // Every edge into `from` now leads to `to`.
  void redirect(int from, int to) {
    for (int p : preds_[from]) {
      Node& n = nodes_[p];
      if (n.kind == PlanNode::Kind::kAction && n.next == from) n.next = to;
      for (auto& [label, child] : n.on) {
        if (child == from) child = to;
      }
      preds_[to].push_back(p);
    }
    if (root_ == from) root_ = to;
    preds_[from].clear();
  }

  void removeAll(ImproveStats& stats) {
    for (bool changed = true; changed;) {
      changed = false;
      for (int x : order()) {
        if (nodes_[x].kind != PlanNode::Kind::kAction || removed_[x]) continue;
        if (tryRemove(x, stats)) {
          changed = true;
          replayAll();
        }
      }
    }
  }

  // --- re-ordering (reorder.h) -------------------------------------------
  // A sensing action and its branch are moved up into the stretch of plan
  // before them; below each outcome, the rest of the stretch and the
  // outcome's own stretch then go in one, re-ordered where that takes fewer
  // steps (an arm picks up the bottle it has just learnt is empty instead of
  // parking). Outcomes that gain nothing get the rest of the stretch as it
  // was. Every branch is as long as before or shorter; the plan's nodes grow
  // by at most ImproveOptions::max_growth. Each change copies a stretch, so
  // only sensing on a longest branch is moved: the plan's depth is what it
  // shortens.

  static constexpr std::size_t kMaxStretch = 32;

  bool plainAction(int x) const {
    return x >= 0 && nodes_[x].kind == PlanNode::Kind::kAction && !nodes_[x].action.sensing;
  }
  bool sensesForBranch(int x) const {
    const Node& n = nodes_[x];
    return n.kind == PlanNode::Kind::kAction && n.action.sensing && n.next >= 0 &&
           nodes_[n.next].kind == PlanNode::Kind::kBranch;
  }

  // The nodes on a longest branch, parents before children.
  std::vector<int> onLongest() {
    const std::vector<int> parents_first = order();
    std::vector<int> down(nodes_.size(), 0), up(nodes_.size(), -1);
    auto own = [&](int i) { return nodes_[i].kind == PlanNode::Kind::kAction ? 1 : 0; };
    for (auto it = parents_first.rbegin(); it != parents_first.rend(); ++it) {
      for (int c : successors(*it)) down[*it] = std::max(down[*it], down[c] + own(*it));
    }
    up[root_] = 0;
    for (int i : parents_first) {
      for (int c : successors(i)) up[c] = std::max(up[c], up[i] + own(i));
    }
    std::vector<int> out;
    for (int i : parents_first) {
      if (up[i] + down[i] == down[root_]) out.push_back(i);
    }
    return out;
  }

  // True if the plan changed.
  bool reorderAll(ImproveStats& stats) {
    const auto budget = static_cast<std::size_t>(options_.max_growth * static_cast<double>(order().size()));
    bool any = false;
    for (bool changed = true; changed;) {
      changed = false;
      for (int x : onLongest()) {
        if (sensesForBranch(x) && tryReorder(x, budget, stats)) {
          changed = any = true;
          break;  // new nodes: the order again
        }
      }
    }
    return any;
  }

  struct Reordering {
    int gain = 0;       // actions fewer, summed over the outcomes
    std::size_t k = 0;  // the sensing goes before chain[k]
    // Per outcome: its label, the nodes whose actions it takes in order, and where it goes on.
    std::vector<std::tuple<std::string, std::vector<int>, int>> outcomes;
  };

  // Sensing x before chain[k], as seen from the first state chain[k] is reached with.
  Reordering reordering(int x, const std::vector<int>& chain, std::size_t k) {
    Reordering r;
    r.k = k;
    const Node& top = nodes_[chain[k]];
    if (top.entries.empty()) return r;
    KState sensed;
    if (!task_.applicable(nodes_[x].action, top.entries.front()) ||
        !task_.apply(nodes_[x].action, top.entries.front(), sensed))
      return r;
    const Node& branch = nodes_[nodes_[x].next];
    const BranchPoint& b = branch.branch;
    const bool known =
        b.on_value ? task_.value(sensed, b.id) >= 0 : (task_.knownTrue(sensed, b.id) || task_.knownFalse(sensed, b.id));
    const bool whether = b.on_value ? task_.valueKnownWhether(sensed, b.id) : task_.knownWhether(sensed, b.id);
    if (known || !whether) return r;
    std::vector<std::pair<std::string, KState>> outcomes;
    task_.branchOutcomes(sensed, b, outcomes);
    if (outcomes.empty()) return r;
    const std::vector<int> rest(chain.begin() + static_cast<std::ptrdiff_t>(k), chain.end());
    for (auto& [label, state] : outcomes) {
      auto on = std::find_if(branch.on.begin(), branch.on.end(), [&](const auto& e) { return e.first == label; });
      if (on == branch.on.end()) return Reordering{};
      std::vector<int> stretch = rest;
      int cont = on->second;
      while (plainAction(cont) && stretch.size() < rest.size() + kMaxStretch) {
        stretch.push_back(cont);
        cont = nodes_[cont].next;
      }
      std::tuple<std::string, std::vector<int>, int> kept{label, rest, on->second};
      if (stretch.size() > rest.size()) {
        std::vector<const GroundAction*> actions;
        for (int i : stretch) actions.push_back(&nodes_[i].action);
        // Where the stretch ends as it is: a continuation that other paths
        // share must be reached as they reach it (below a shared node a
        // scene plan's arms stand in one place); one used only here need
        // only be valid.
        KState as_is = state, next;
        for (int i : stretch) {
          if (!task_.applicable(nodes_[i].action, as_is) || !task_.apply(nodes_[i].action, as_is, next)) {
            return Reordering{};
          }
          as_is = std::move(next);
        }
        const bool shared = preds_[cont].size() > 1;
        const auto order = reorderStretch(task_, actions, state, stretch.size() - 1, [&](const KState& end) {
          return (!shared || task_.agreeOn(end, as_is, nodes_[cont].footprint)) && validFrom(cont, end);
        });
        if (order) {
          std::vector<int> ids;
          for (int i : *order) ids.push_back(stretch[static_cast<std::size_t>(i)]);
          r.gain += static_cast<int>(stretch.size() - ids.size());
          kept = {label, std::move(ids), cont};
        }
      }
      r.outcomes.push_back(std::move(kept));
    }
    return r;
  }

  // A copy of node `of` (its action or branch) going on to `next`.
  int copyNode(int of, int next) {
    Node n;
    n.source = nodes_[of].source;
    n.kind = nodes_[of].kind;
    n.action = nodes_[of].action;
    n.branch = nodes_[of].branch;
    n.next = next;
    nodes_.push_back(std::move(n));
    removed_.push_back(0);
    return static_cast<int>(nodes_.size()) - 1;
  }

  bool tryReorder(int x, std::size_t budget, ImproveStats& stats) {
    std::vector<int> before = preds_[x];
    std::sort(before.begin(), before.end());
    before.erase(std::unique(before.begin(), before.end()), before.end());
    for (int p : before) {
      if (!plainAction(p) || nodes_[p].next != x || !reorder_tried_.insert({x, p}).second) continue;
      // The stretch that leads to x through p alone.
      std::vector<int> chain{p};
      while (chain.size() < kMaxStretch && preds_[chain.front()].size() == 1) {
        const int q = preds_[chain.front()][0];
        if (!plainAction(q) || nodes_[q].next != chain.front()) break;
        chain.insert(chain.begin(), q);
      }
      Reordering best;
      for (std::size_t k = 0; k < chain.size(); ++k) {
        checkLimits();
        Reordering r = reordering(x, chain, k);
        if (r.gain > 0 && r.gain >= best.gain) best = std::move(r);  // ties: the later k copies less
      }
      if (best.gain <= 0) continue;
      ++stats.tried;
      if (applyReordering(x, chain, best, budget)) {
        stats.reordered += best.gain;
        return true;
      }
    }
    return false;
  }

  // Builds the re-ordering and replays the whole plan with it; undone when
  // it does not hold from every state or makes the plan too big.
  bool applyReordering(int x, const std::vector<int>& chain, const Reordering& r, std::size_t budget) {
    const std::size_t count = nodes_.size();
    std::vector<std::pair<int, std::vector<std::pair<std::string, int>>>> edges;
    edges.reserve(count);
    for (const Node& n : nodes_) edges.emplace_back(n.next, n.on);
    const int root = root_;

    std::vector<std::pair<std::string, int>> on;
    for (const auto& [label, ids, cont] : r.outcomes) {
      int next = cont;
      for (auto it = ids.rbegin(); it != ids.rend(); ++it) next = copyNode(*it, next);
      on.emplace_back(label, next);
    }
    const int branch = copyNode(nodes_[x].next, -1);
    nodes_[branch].on = std::move(on);
    const int sense = copyNode(x, branch);
    preds_.resize(nodes_.size());
    redirect(chain[r.k], sense);
    auto restore = [&] {
      nodes_.resize(count);
      removed_.resize(count);
      for (std::size_t i = 0; i < count; ++i) std::tie(nodes_[i].next, nodes_[i].on) = edges[i];
      root_ = root;
    };
    try {
      computeFootprints();
      for (Node& n : nodes_) n.entries.clear();
      if (order().size() <= budget && validFrom(root_, task_.initial())) return true;
    } catch (const Stop&) {
      restore();  // a limit in the middle of the check: the plan as it was (write() needs only its edges)
      throw;
    }
    restore();
    replayAll();
    return false;
  }

  // Takes out x alone, or x and a later action on its stretch; true if one did.
  bool tryRemove(int x, ImproveStats& stats) {
    const int after = nodes_[x].next;
    ++stats.tried;
    bool ok = true;
    for (const KState& s : std::vector<KState>(nodes_[x].entries)) {
      if (!validFrom(after, s)) {
        ok = false;
        break;
      }
    }
    if (ok) {
      redirect(x, after);
      removed_[x] = 1;
      ++stats.removed;
      return true;
    }
    // x and y: the nodes from after to y follow one another alone.
    int y = after;
    for (int step = 0; step < options_.window; ++step) {
      if (y < 0 || nodes_[y].kind != PlanNode::Kind::kAction || preds_[y].size() != 1) return false;
      const int z = nodes_[y].next;
      ++stats.tried;
      if (pairValid(x, after, y, z)) {
        // x's predecessors go to `after` (or past y when y is `after`), and y's predecessor past y.
        if (y == after) {
          redirect(x, z);
        } else {
          int before_y = preds_[y][0];
          nodes_[before_y].next = z;
          preds_[z].push_back(before_y);
          preds_[y].clear();
          redirect(x, after);
        }
        removed_[x] = removed_[y] = 1;
        stats.removed += 2;
        return true;
      }
      y = nodes_[y].next;
    }
    return false;
  }

  // Whether, from every entry of x, the actions after x up to y (not y) apply
  // and the subplan at z is valid after them.
  bool pairValid(int x, int after, int y, int z) {
    std::vector<std::pair<int, KState>> stretch;
    for (const KState& s : std::vector<KState>(nodes_[x].entries)) {
      KState state = s;
      for (int cur = after; cur != y; cur = nodes_[cur].next) {
        checkLimits();
        KState next;
        stretch.emplace_back(cur, state);
        if (!task_.applicable(nodes_[cur].action, state) || !task_.apply(nodes_[cur].action, state, next)) {
          return false;
        }
        state = std::move(next);
      }
      if (!validFrom(z, state)) return false;
    }
    for (auto& [node, st] : stretch) {
      if (!entered(node, st)) nodes_[node].entries.push_back(std::move(st));
    }
    return true;
  }

  // The plan as it is now: the original nodes with their edges redirected,
  // only what the root reaches.
  Plan write() const {
    Plan out;
    out.nodes.reserve(nodes_.size());
    for (const Node& n : nodes_) {
      PlanNode p = plan_.nodes[static_cast<std::size_t>(n.source)];
      p.next = n.next;
      p.on = n.on;
      out.nodes.push_back(std::move(p));
    }
    out.root = root_;
    return out.compacted();
  }
};

}  // namespace

Plan improvePlan(const GroundTask& task, const Plan& plan, const ImproveOptions& options, ImproveStats* stats) {
  ImproveStats local;
  ImproveStats& st = stats ? *stats : local;
  const auto start = std::chrono::steady_clock::now();
  const PlanShape before = plan.shape();
  st.depth_before = before.depth;
  st.actions_before = before.actions;
  Plan out = plan.empty() ? plan : Improver(task, plan, options).run(st);
  const PlanShape after = out.shape();
  st.depth_after = after.depth;
  st.actions_after = after.actions;
  st.time_ms = millisSince(start);
  return out;
}

}  // namespace kvp::knowledge
