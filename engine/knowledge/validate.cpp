#include "knowledge/validate.h"

#include <cctype>
#include <functional>
#include <memory>

namespace kvp::knowledge {

bool splitGroundName(const std::string& text, std::string& name, std::vector<std::string>& args) {
  args.clear();
  auto trim = [](std::string s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.erase(s.begin());
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
    return s;
  };
  std::size_t open = text.find('(');
  if (open == std::string::npos) {
    name = trim(text);
    return !name.empty();
  }
  if (text.back() != ')') return false;
  name = trim(text.substr(0, open));
  std::string inner = text.substr(open + 1, text.size() - open - 2);
  std::size_t start = 0;
  if (trim(inner).empty()) return !name.empty();
  while (true) {
    std::size_t comma = inner.find(',', start);
    std::string part = trim(inner.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (part.empty()) return false;
    args.push_back(part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return !name.empty();
}

namespace {

// The constants named, or false with the error.
bool constants(const GroundTask& task, const std::vector<std::string>& names, std::vector<int>& out,
               std::string& error) {
  out.clear();
  for (const auto& n : names) {
    int c = task.domain().findConstant(n);
    if (c < 0) {
      error = "unknown constant '" + n + "'";
      return false;
    }
    out.push_back(c);
  }
  return true;
}

}  // namespace

ResolvedNode resolveNode(const GroundTask& task, const PlanNode& n) {
  ResolvedNode r;
  std::vector<int> args;
  if (n.kind == PlanNode::Kind::kAction) {
    r.call = n.action + "(";
    for (std::size_t k = 0; k < n.args.size(); ++k) r.call += (k ? ", " : "") + n.args[k];
    r.call += ")";
    const int schema = task.domain().findAction(n.action);
    if (schema < 0) {
      r.error = "unknown action '" + n.action + "'";
    } else if (const ActionDecl& decl = task.domain().actions[schema]; decl.params.size() != n.args.size()) {
      r.error = "action " + n.action + " takes " + std::to_string(decl.params.size()) +
                " argument(s), the plan gives " + std::to_string(n.args.size());
    } else if (constants(task, n.args, args, r.error)) {
      for (std::size_t k = 0; k < args.size() && r.error.empty(); ++k) {
        if (!task.domain().isSubtype(task.domain().constants[args[k]].type, decl.params[k].type)) {
          r.error = "argument " + n.args[k] + " is not of type " + task.domain().types[decl.params[k].type].name;
        }
      }
      if (r.error.empty()) {
        r.action = task.instantiate(schema, args);
        r.ok = true;
      }
    }
  } else if (n.kind == PlanNode::Kind::kBranch) {
    std::string name;
    std::vector<std::string> names;
    if (!splitGroundName(n.branch, name, names) || !constants(task, names, args, r.error)) {
      if (r.error.empty()) r.error = "cannot read the branch formula '" + n.branch + "'";
    } else {
      r.branch.on_value = n.on_value;
      r.branch.id = n.on_value ? task.findFunction(name, args) : task.findAtom(name, args);
      if (r.branch.id < 0) {
        r.error = std::string("'") + n.branch + "' is not a " + (n.on_value ? "function" : "predicate") +
                  " instance of this task";
      } else {
        r.ok = true;
      }
    }
  } else {
    r.ok = true;
  }
  return r;
}

namespace {

class Replayer {
 public:
  Replayer(const GroundTask& task, const Plan& plan) : task_(task), plan_(plan) {}

  PlanCheck run() {
    if (plan_.root < 0 || plan_.root >= static_cast<int>(plan_.nodes.size())) {
      return fail(plan_.root, "root", "the plan has no root node");
    }
    if (!task_.initialConsistent()) return fail(plan_.root, "root", "the initial knowledge is inconsistent");
    if (!wellFormed()) return result_;
    walk(plan_.root, task_.initial(), "");
    return result_;
  }

 private:
  const GroundTask& task_;
  const Plan& plan_;
  PlanCheck result_;
  using Resolved = ResolvedNode;
  std::vector<std::unique_ptr<Resolved>> resolved_;
  // Subplans already replayed from a state, per node: a later state that
  // agrees with one of them on the subplan's footprint replays it alike.
  struct Replayed {
    KState state;
    std::int64_t leaves;
  };
  std::vector<std::vector<Replayed>> replayed_;
  std::vector<std::unique_ptr<Footprint>> footprints_;  // null where a node below cannot be read
  std::vector<std::unique_ptr<Footprint>> closed_;      // the same, closed, where asked for
  std::vector<int> order_;                              // reachable nodes, children before parents

  PlanCheck fail(int node, const std::string& path, const std::string& message) {
    if (result_.valid) {
      result_.valid = false;
      result_.node = node;
      result_.path = path;
      result_.message = message;
    }
    return result_;
  }

  // Every edge leads to a node of the plan and no path comes back to a node
  // it passed (a plan built in code need not have been read by fromJson,
  // which checks the same). Iterative: plans can be deep.
  bool wellFormed() {
    const int n = static_cast<int>(plan_.nodes.size());
    auto edges = [&](int i) {
      std::vector<int> out;
      const PlanNode& node = plan_.nodes[static_cast<std::size_t>(i)];
      if (node.kind == PlanNode::Kind::kAction) out.push_back(node.next);
      for (const auto& [label, child] : node.on) out.push_back(child);
      return out;
    };
    std::vector<char> state(plan_.nodes.size(), 0);  // 0 new, 1 on the path, 2 done
    std::vector<std::pair<int, std::size_t>> stack{{plan_.root, 0}};
    state[static_cast<std::size_t>(plan_.root)] = 1;
    while (!stack.empty()) {
      auto& [i, k] = stack.back();
      const std::vector<int> out = edges(i);
      if (k == out.size()) {
        state[static_cast<std::size_t>(i)] = 2;
        order_.push_back(i);
        stack.pop_back();
        continue;
      }
      const int j = out[k++];
      const std::string here = "nodes[" + std::to_string(i) + "]";
      if (j < 0 || j >= n) {
        fail(i, here, "refers to node " + std::to_string(j) + ", but the plan has " + std::to_string(n) + " nodes");
        return false;
      }
      if (state[static_cast<std::size_t>(j)] == 1) {
        fail(i, here, "the plan has a cycle through node " + std::to_string(j));
        return false;
      }
      if (state[static_cast<std::size_t>(j)] == 0) {
        state[static_cast<std::size_t>(j)] = 1;
        stack.emplace_back(j, 0);
      }
    }
    return true;
  }

  // Reads node i's action or branch point (resolveNode), once.
  const Resolved& resolve(int i) {
    if (resolved_.empty()) resolved_.resize(plan_.nodes.size());
    if (!resolved_[i]) resolved_[i] = std::make_unique<Resolved>(resolveNode(task_, plan_.nodes[i]));
    return *resolved_[i];
  }

  // What the subplan at node i can read or write; nullptr if a node below
  // cannot be read (the replay then reports it). All nodes at once, children
  // before parents (order_), so a long plan needs no deep recursion.
  const Footprint* footprint(int i) {
    if (footprints_.empty()) {
      footprints_.resize(plan_.nodes.size());
      for (int j : order_) {
        const Resolved& r = resolve(j);
        if (!r.ok) continue;
        const PlanNode& n = plan_.nodes[static_cast<std::size_t>(j)];
        Footprint f = task_.emptyFootprint();
        bool ok = true;
        auto below = [&](int c) {
          const Footprint* g = footprints_[static_cast<std::size_t>(c)].get();
          if (g) f.unite(*g);
          ok = ok && g != nullptr;
        };
        switch (n.kind) {
          case PlanNode::Kind::kDone: task_.touchGoal(f); break;
          case PlanNode::Kind::kAction:
            task_.touch(r.action, f);
            below(n.next);
            break;
          case PlanNode::Kind::kBranch:
            task_.touch(r.branch, f);
            for (const auto& [label, child] : n.on) below(child);
            break;
        }
        if (ok) footprints_[static_cast<std::size_t>(j)] = std::make_unique<Footprint>(std::move(f));
      }
    }
    return footprints_[static_cast<std::size_t>(i)].get();
  }

  // The footprint of the subplan at node i as a whole (GroundTask::close).
  const Footprint* closedFootprint(int i) {
    const Footprint* f = footprint(i);
    if (!f) return nullptr;
    if (closed_.empty()) closed_.resize(plan_.nodes.size());
    auto& c = closed_[static_cast<std::size_t>(i)];
    if (!c) c = std::make_unique<Footprint>(task_.close(*f));
    return c.get();
  }

  // Whether the subplan at `node` was replayed, valid, from a state that
  // agrees with `state` on its footprint; counts its leaves again if so.
  bool replayedAlike(int node, const KState& state) {
    if (replayed_.empty() || replayed_[node].empty()) return false;
    const Footprint* f = closedFootprint(node);
    if (!f) return false;
    for (const Replayed& r : replayed_[node]) {
      if (task_.agreeOn(state, r.state, *f)) {
        result_.leaves += r.leaves;
        return true;
      }
    }
    return false;
  }

  void remember(int node, KState state, std::int64_t leaves) {
    if (replayed_.empty()) replayed_.resize(plan_.nodes.size());
    if (footprint(node)) replayed_[node].push_back({std::move(state), leaves});
  }

  void walk(int i, KState state, std::string path) {
    while (result_.valid) {
      ++result_.steps;
      const PlanNode& n = plan_.nodes[i];
      std::string here = (path.empty() ? "" : path + " > ") + "nodes[" + std::to_string(i) + "]";
      if (n.kind == PlanNode::Kind::kDone) {
        ++result_.leaves;
        if (!task_.isGoal(state)) fail(i, here + " done", "the goal is not known to hold here");
        return;
      }
      if (n.kind == PlanNode::Kind::kAction) {
        const Resolved& r = resolve(i);
        if (!r.ok) {
          fail(i, here + " " + n.action, r.error);
          return;
        }
        const std::string& call = r.call;
        here = (path.empty() ? "" : path + " > ") + "nodes[" + std::to_string(i) + "] " + call;
        const GroundAction& a = r.action;
        if (!task_.holds(a.pre, state)) {
          fail(i, here, "the precondition of " + call + " is not known to hold");
          return;
        }
        KState next;
        if (!task_.apply(a, state, next)) {
          fail(i, here, "applying " + call + " makes the knowledge inconsistent");
          return;
        }
        state = std::move(next);
        path = here;
        i = n.next;
        continue;
      }
      // Branch.
      here += " branch " + n.branch;
      const Resolved& r = resolve(i);
      if (!r.ok) {
        fail(i, here, r.error);
        return;
      }
      const BranchPoint& b = r.branch;
      std::vector<std::pair<std::string, KState>> outcomes;
      bool known =
          n.on_value ? task_.value(state, b.id) >= 0 : (task_.knownTrue(state, b.id) || task_.knownFalse(state, b.id));
      bool sensed = n.on_value ? task_.valueKnownWhether(state, b.id) : task_.knownWhether(state, b.id);
      if (!sensed && !known) {
        fail(i, here,
             std::string("branching on ") + n.branch + ", but it is not " +
                 (n.on_value ? "known-value (Kv)" : "known-whether (Kw)") + " here");
        return;
      }
      if (known) {
        // Already known: only the matching outcome can occur.
        std::string label = n.on_value ? task_.constantName(task_.value(state, b.id))
                                       : (task_.knownTrue(state, b.id) ? "true" : "false");
        outcomes.emplace_back(label, state);
      } else {
        task_.branchOutcomes(state, b, outcomes);
        if (outcomes.empty()) {
          fail(i, here,
               "branching on " + n.branch + " has no possible outcome" +
                   (n.on_value ? " (its function has no value the knowledge allows)" : ""));
          return;
        }
      }
      for (auto& [label, child] : outcomes) {
        int target = -1;
        for (const auto& [l, c] : n.on) {
          if (l == label) target = c;
        }
        if (target < 0) {
          fail(i, here, "no branch for the outcome '" + label + "'");
          return;
        }
        if (target >= static_cast<int>(plan_.nodes.size())) {
          fail(i, here, "the outcome '" + label + "' refers to a node the plan does not have");
          return;
        }
        if (replayedAlike(target, child)) continue;
        const std::int64_t leaves_before = result_.leaves;
        walk(target, child, here + "=" + label);
        if (!result_.valid) return;
        remember(target, std::move(child), result_.leaves - leaves_before);
      }
      return;
    }
  }
};

}  // namespace

PlanCheck validatePlan(const GroundTask& task, const Plan& plan) { return Replayer(task, plan).run(); }

}  // namespace kvp::knowledge
