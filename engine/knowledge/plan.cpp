#include "knowledge/plan.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <functional>
#include <map>

#include "core/error.h"
#include "core/json_reader.h"

namespace kvp::knowledge {

std::string PlanNode::call() const {
  std::string s = action + "(";
  for (std::size_t i = 0; i < args.size(); ++i) s += (i ? ", " : "") + args[i];
  return s + ")";
}

std::vector<int> Plan::uses() const {
  std::vector<int> out(nodes.size(), 0);
  if (root < 0 || root >= static_cast<int>(nodes.size())) return out;
  std::vector<char> reached(nodes.size(), 0);
  std::vector<int> todo{root};
  reached[static_cast<std::size_t>(root)] = 1;
  ++out[static_cast<std::size_t>(root)];
  auto use = [&](int i) {
    if (i < 0 || i >= static_cast<int>(nodes.size())) return;
    ++out[static_cast<std::size_t>(i)];
    if (!reached[static_cast<std::size_t>(i)]) {
      reached[static_cast<std::size_t>(i)] = 1;
      todo.push_back(i);
    }
  };
  while (!todo.empty()) {
    const PlanNode& n = nodes[static_cast<std::size_t>(todo.back())];
    todo.pop_back();
    if (n.kind == PlanNode::Kind::kAction) use(n.next);
    for (const auto& [label, child] : n.on) use(child);
  }
  return out;
}

int Plan::addDone() {
  nodes.push_back(PlanNode{});
  return static_cast<int>(nodes.size()) - 1;
}

int Plan::addAction(std::string action, std::vector<std::string> args, int next) {
  PlanNode n;
  n.kind = PlanNode::Kind::kAction;
  n.action = std::move(action);
  n.args = std::move(args);
  n.next = next;
  nodes.push_back(std::move(n));
  return static_cast<int>(nodes.size()) - 1;
}

int Plan::addBranch(std::string branch, bool on_value, std::vector<std::pair<std::string, int>> on) {
  PlanNode n;
  n.kind = PlanNode::Kind::kBranch;
  n.branch = std::move(branch);
  n.on_value = on_value;
  n.on = std::move(on);
  nodes.push_back(std::move(n));
  return static_cast<int>(nodes.size()) - 1;
}

PlanShape Plan::shape() const {
  PlanShape total;
  if (root < 0) return total;
  // Per node: shape of the subtree below it (memoized; plans are acyclic).
  std::vector<PlanShape> memo(nodes.size());
  std::vector<char> done(nodes.size(), 0);
  std::function<PlanShape(int)> visit = [&](int i) -> PlanShape {
    if (done[i]) return memo[i];
    const PlanNode& n = nodes[i];
    PlanShape s;
    switch (n.kind) {
      case PlanNode::Kind::kDone: s.leaves = 1; break;
      case PlanNode::Kind::kAction: {
        PlanShape c = visit(n.next);
        s = c;
        s.actions += 1;
        s.depth = c.depth + 1;
        break;
      }
      case PlanNode::Kind::kBranch:
        s.branches = 1;
        for (const auto& [label, child] : n.on) {
          PlanShape c = visit(child);
          s.actions += c.actions;
          s.branches += c.branches;
          s.leaves += c.leaves;
          s.depth = std::max(s.depth, c.depth);
        }
        break;
    }
    done[i] = 1;
    return memo[i] = s;
  };
  return visit(root);
}

namespace {

// Calls visit(i) once for every node reachable from `from`, its children
// first (in their order). Iterative: plans can be deep.
template <class Visit>
void visitChildrenFirst(const std::vector<PlanNode>& nodes, int from, Visit visit) {
  std::vector<bool> seen(nodes.size(), false);
  std::vector<std::pair<int, bool>> stack{{from, false}};
  while (!stack.empty()) {
    auto [i, children_done] = stack.back();
    stack.pop_back();
    const auto at = static_cast<std::size_t>(i);
    if (children_done) {
      visit(i);
      continue;
    }
    if (seen[at]) continue;
    seen[at] = true;
    stack.push_back({i, true});
    const PlanNode& n = nodes[at];
    if (n.kind == PlanNode::Kind::kAction) stack.push_back({n.next, false});
    for (auto it = n.on.rbegin(); it != n.on.rend(); ++it) stack.push_back({it->second, false});
  }
}

}  // namespace

Plan Plan::compacted(int from) const {
  Plan out;
  if (from < 0) from = root;
  if (from < 0) return out;
  std::vector<int> mapped(nodes.size(), -1);
  visitChildrenFirst(nodes, from, [&](int i) {
    const PlanNode& n = nodes[static_cast<std::size_t>(i)];
    int j = -1;
    if (n.kind == PlanNode::Kind::kDone) {
      j = out.addDone();
    } else if (n.kind == PlanNode::Kind::kAction) {
      j = out.addAction(n.action, n.args, mapped[static_cast<std::size_t>(n.next)]);
    } else {
      std::vector<std::pair<std::string, int>> on;
      for (const auto& [label, child] : n.on) on.emplace_back(label, mapped[static_cast<std::size_t>(child)]);
      j = out.addBranch(n.branch, n.on_value, std::move(on));
    }
    mapped[static_cast<std::size_t>(i)] = j;
  });
  out.root = mapped[static_cast<std::size_t>(from)];
  return out;
}

PlanCost Plan::cost(const std::function<double(int node)>& action_cost,
                    const std::function<double(int node, const std::string& label)>& probability) const {
  if (root < 0) return {};
  std::vector<PlanCost> memo(nodes.size());  // a shared subplan costs the same in each use
  visitChildrenFirst(nodes, root, [&](int i) {
    const PlanNode& n = nodes[static_cast<std::size_t>(i)];
    PlanCost c;
    if (n.kind == PlanNode::Kind::kAction) {
      const PlanCost& rest = memo[static_cast<std::size_t>(n.next)];
      const double own = action_cost(i);
      c = {own + rest.worst, own + rest.expected};
    } else if (n.kind == PlanNode::Kind::kBranch && !n.on.empty()) {
      std::vector<double> chance(n.on.size(), 1.0);
      if (probability) {
        for (std::size_t k = 0; k < n.on.size(); ++k) chance[k] = std::max(0.0, probability(i, n.on[k].first));
      }
      double sum = 0;
      for (double p : chance) sum += p;
      if (sum <= 0) {
        std::fill(chance.begin(), chance.end(), 1.0);
        sum = static_cast<double>(chance.size());
      }
      for (std::size_t k = 0; k < n.on.size(); ++k) {
        const PlanCost& child = memo[static_cast<std::size_t>(n.on[k].second)];
        c.worst = std::max(c.worst, child.worst);
        c.expected += chance[k] / sum * child.expected;
      }
    }
    memo[static_cast<std::size_t>(i)] = c;
  });
  return memo[static_cast<std::size_t>(root)];
}

nlohmann::ordered_json Plan::toJson() const {
  using nlohmann::ordered_json;
  ordered_json j;
  j["root"] = root;
  ordered_json arr = ordered_json::array();
  for (const PlanNode& n : nodes) {
    ordered_json o;
    switch (n.kind) {
      case PlanNode::Kind::kDone: o["done"] = true; break;
      case PlanNode::Kind::kAction:
        o["action"] = n.action;
        o["args"] = n.args;
        o["next"] = n.next;
        break;
      case PlanNode::Kind::kBranch: {
        o["branch"] = n.branch;
        o["kind"] = n.on_value ? "Kv" : "Kw";
        ordered_json on = ordered_json::object();
        for (const auto& [label, child] : n.on) on[label] = child;
        o["on"] = std::move(on);
        break;
      }
    }
    arr.push_back(std::move(o));
  }
  j["nodes"] = std::move(arr);
  return j;
}

std::string Plan::toText() const {
  if (root < 0) return "(no plan)\n";
  // A subplan reached from more than one place is printed once, headed
  // "subplan N:", and each later use reads "continue as subplan N": read as
  // a tree, a plan can be exponentially larger than its node table.
  const std::vector<int> uses = this->uses();
  std::vector<char> printed(nodes.size(), 0);
  std::string out;
  std::function<void(int, int)> walk = [&](int i, int depth) {
    std::string pad(static_cast<std::size_t>(2 * depth), ' ');
    while (true) {
      const PlanNode& n = nodes[static_cast<std::size_t>(i)];
      if (n.kind == PlanNode::Kind::kDone) {
        out += pad + "done\n";
        return;
      }
      if (uses[static_cast<std::size_t>(i)] > 1) {
        if (printed[static_cast<std::size_t>(i)]) {
          out += pad + "continue as subplan " + std::to_string(i) + "\n";
          return;
        }
        printed[static_cast<std::size_t>(i)] = 1;
        out += pad + "subplan " + std::to_string(i) + ":\n";
      }
      if (n.kind == PlanNode::Kind::kAction) {
        out += pad + n.call() + "\n";
        i = n.next;
        continue;
      }
      out += pad + "branch " + n.branch + (n.on_value ? " (value)" : "") + "\n";
      for (const auto& [label, child] : n.on) {
        out += pad + "  " + label + ":\n";
        walk(child, depth + 2);
      }
      return;
    }
  };
  walk(root, 0);
  return out;
}

std::string Plan::toDot() const {
  auto esc = [](const std::string& s) {
    std::string o;
    for (char c : s) {
      if (c == '"' || c == '\\') o += '\\';
      o += c;
    }
    return o;
  };
  std::string out = "digraph plan {\n  node [fontname=\"Helvetica\"];\n";
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const PlanNode& n = nodes[i];
    std::string id = "n" + std::to_string(i);
    switch (n.kind) {
      case PlanNode::Kind::kDone: out += "  " + id + " [shape=doublecircle,label=\"done\"];\n"; break;
      case PlanNode::Kind::kAction: {
        out += "  " + id + " [shape=box,label=\"" + esc(n.call()) + "\"];\n";
        out += "  " + id + " -> n" + std::to_string(n.next) + ";\n";
        break;
      }
      case PlanNode::Kind::kBranch:
        out += "  " + id + " [shape=diamond,label=\"" + esc(n.branch) + "\"];\n";
        for (const auto& [label, child] : n.on) {
          out += "  " + id + " -> n" + std::to_string(child) + " [label=\"" + esc(label) + "\"];\n";
        }
        break;
    }
  }
  if (root >= 0) out += "  start [shape=point];\n  start -> n" + std::to_string(root) + ";\n";
  return out + "}\n";
}

Plan Plan::fromJson(std::string_view text, const std::string& file) {
  // Ordered, so that a branch keeps its outcomes in the order written.
  nlohmann::ordered_json j = parseOrderedJson(text, file);
  auto fail = [&](const std::string& path, const std::string& what) -> void {
    throw ValidationError(what, Location{file, 0, 0, path});
  };
  std::string prefix;
  if (j.is_object() && j.contains("plan") && !j.contains("nodes")) {
    j = j["plan"];
    prefix = "plan.";
  }
  if (!j.is_object()) fail(prefix.empty() ? "$" : prefix.substr(0, prefix.size() - 1), "expected a plan object");
  if (!j.contains("root") || !j["root"].is_number_integer()) fail(prefix + "root", "expected an integer node index");
  if (!j.contains("nodes") || !j["nodes"].is_array()) fail(prefix + "nodes", "expected an array of nodes");
  Plan p;
  const auto& arr = j["nodes"];
  const int count = static_cast<int>(arr.size());
  auto index = [&](const nlohmann::ordered_json& v, const std::string& path) -> int {
    if (!v.is_number_integer()) fail(path, "expected an integer node index");
    long long x = v.get<long long>();
    if (x < 0 || x >= count) {
      fail(path, "refers to node " + std::to_string(x) + ", but there are " + std::to_string(count) + " nodes");
    }
    return static_cast<int>(x);
  };
  p.root = index(j["root"], prefix + "root");
  for (int i = 0; i < count; ++i) {
    const auto& o = arr[i];
    std::string path = prefix + "nodes[" + std::to_string(i) + "]";
    if (!o.is_object()) fail(path, "expected an object");
    PlanNode n;
    if (o.contains("done")) {
      if (!o["done"].is_boolean() || !o["done"].get<bool>()) fail(path + ".done", "expected true");
    } else if (o.contains("action")) {
      n.kind = PlanNode::Kind::kAction;
      if (!o["action"].is_string()) fail(path + ".action", "expected a string");
      n.action = o["action"].get<std::string>();
      if (o.contains("args")) {
        if (!o["args"].is_array()) fail(path + ".args", "expected an array of strings");
        for (std::size_t k = 0; k < o["args"].size(); ++k) {
          if (!o["args"][k].is_string()) fail(path + ".args[" + std::to_string(k) + "]", "expected a string");
          n.args.push_back(o["args"][k].get<std::string>());
        }
      }
      if (!o.contains("next")) fail(path + ".next", "missing: an action node needs 'next'");
      n.next = index(o["next"], path + ".next");
    } else if (o.contains("branch")) {
      n.kind = PlanNode::Kind::kBranch;
      if (!o["branch"].is_string()) fail(path + ".branch", "expected a string");
      n.branch = o["branch"].get<std::string>();
      if (o.contains("kind")) {
        if (!o["kind"].is_string() || (o["kind"] != "Kw" && o["kind"] != "Kv"))
          fail(path + ".kind", "expected \"Kw\" or \"Kv\"");
        n.on_value = o["kind"] == "Kv";
      }
      if (!o.contains("on") || !o["on"].is_object() || o["on"].empty()) {
        fail(path + ".on", "expected an object mapping outcomes to node indices");
      }
      for (auto it = o["on"].begin(); it != o["on"].end(); ++it) {
        n.on.emplace_back(it.key(), index(it.value(), path + ".on." + it.key()));
      }
      if (!o.contains("kind")) n.on_value = !(o["on"].contains("true") || o["on"].contains("false"));
    } else {
      fail(path, "expected an action, branch or done node");
    }
    p.nodes.push_back(std::move(n));
  }
  // Plans must be acyclic (every path ends in a leaf).
  std::vector<int> state(p.nodes.size(), 0);
  std::function<void(int, const std::string&)> dfs = [&](int i, const std::string& path) {
    if (state[i] == 2) return;
    if (state[i] == 1) fail(path, "the plan has a cycle through node " + std::to_string(i));
    state[i] = 1;
    const PlanNode& n = p.nodes[i];
    if (n.kind == PlanNode::Kind::kAction) dfs(n.next, prefix + "nodes[" + std::to_string(i) + "].next");
    for (const auto& [label, child] : n.on) dfs(child, prefix + "nodes[" + std::to_string(i) + "].on." + label);
    state[i] = 2;
  };
  dfs(p.root, prefix + "root");
  return p;
}

}  // namespace kvp::knowledge
