#include "knowledge/validate.h"

#include <cctype>
#include <functional>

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

class Replayer {
 public:
  Replayer(const GroundTask& task, const Plan& plan) : task_(task), plan_(plan) {}

  PlanCheck run() {
    if (plan_.root < 0 || plan_.root >= static_cast<int>(plan_.nodes.size())) {
      return fail(plan_.root, "root", "the plan has no root node");
    }
    if (!task_.initialConsistent()) return fail(plan_.root, "root", "the initial knowledge is inconsistent");
    walk(plan_.root, task_.initial(), "");
    return result_;
  }

 private:
  const GroundTask& task_;
  const Plan& plan_;
  PlanCheck result_;

  PlanCheck fail(int node, const std::string& path, const std::string& message) {
    if (result_.valid) {
      result_.valid = false;
      result_.node = node;
      result_.path = path;
      result_.message = message;
    }
    return result_;
  }

  bool constants(const std::vector<std::string>& names, std::vector<int>& out, std::string& error) const {
    out.clear();
    for (const auto& n : names) {
      int c = task_.domain().findConstant(n);
      if (c < 0) {
        error = "unknown constant '" + n + "'";
        return false;
      }
      out.push_back(c);
    }
    return true;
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
        here += " " + n.action;
        int schema = task_.domain().findAction(n.action);
        if (schema < 0) {
          fail(i, here, "unknown action '" + n.action + "'");
          return;
        }
        const ActionDecl& decl = task_.domain().actions[schema];
        if (decl.params.size() != n.args.size()) {
          fail(i, here,
               "action " + n.action + " takes " + std::to_string(decl.params.size()) + " argument(s), the plan gives " +
                   std::to_string(n.args.size()));
          return;
        }
        std::vector<int> args;
        std::string error;
        if (!constants(n.args, args, error)) {
          fail(i, here, error);
          return;
        }
        std::string call = n.action + "(";
        for (std::size_t k = 0; k < n.args.size(); ++k) call += (k ? ", " : "") + n.args[k];
        call += ")";
        here = (path.empty() ? "" : path + " > ") + "nodes[" + std::to_string(i) + "] " + call;
        for (std::size_t k = 0; k < args.size(); ++k) {
          if (!task_.domain().isSubtype(task_.domain().constants[args[k]].type, decl.params[k].type)) {
            fail(i, here,
                 "argument " + n.args[k] + " is not of type " + task_.domain().types[decl.params[k].type].name);
            return;
          }
        }
        GroundAction a = task_.instantiate(schema, args);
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
      std::string name;
      std::vector<std::string> names;
      std::vector<int> args;
      std::string error;
      if (!splitGroundName(n.branch, name, names) || !constants(names, args, error)) {
        fail(i, here, error.empty() ? "cannot read the branch formula '" + n.branch + "'" : error);
        return;
      }
      BranchPoint b;
      b.on_value = n.on_value;
      b.id = n.on_value ? task_.findFunction(name, args) : task_.findAtom(name, args);
      if (b.id < 0) {
        fail(i, here,
             std::string("'") + n.branch + "' is not a " + (n.on_value ? "function" : "predicate") +
                 " instance of this task");
        return;
      }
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
        walk(target, child, here + "=" + label);
        if (!result_.valid) return;
      }
      return;
    }
  }
};

}  // namespace

PlanCheck validatePlan(const GroundTask& task, const Plan& plan) { return Replayer(task, plan).run(); }

}  // namespace kvp::knowledge
