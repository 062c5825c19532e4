#pragma once
// Plans: trees of actions and branches (api/schemas/plan.schema.json).
// Nodes are stored in a table and refer to each other by index, so a subplan
// shared by several branches is stored once; read as a tree, it repeats.

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kvp::knowledge {

struct PlanNode {
  enum class Kind { kAction, kBranch, kDone };
  Kind kind = Kind::kDone;
  // kAction
  std::string action;
  std::vector<std::string> args;
  int next = -1;
  // kBranch: on a Kw formula (outcomes "true"/"false") or a Kv term (one per value)
  std::string branch;
  bool on_value = false;
  std::vector<std::pair<std::string, int>> on;

  // kAction: "action(arg, arg)".
  std::string call() const;
};

struct PlanShape {
  std::int64_t actions = 0;  // action nodes on all root-to-leaf paths, counted once per path position
  std::int64_t branches = 0;
  std::int64_t leaves = 0;
  int depth = 0;  // most actions on one root-to-leaf path
};

// What a plan costs, given what each action costs: on its costliest
// root-to-leaf path, and expected over the outcomes of its branches.
struct PlanCost {
  double worst = 0;
  double expected = 0;
};

class Plan {
 public:
  std::vector<PlanNode> nodes;
  int root = -1;

  bool empty() const { return root < 0; }
  int addDone();
  int addAction(std::string action, std::vector<std::string> args, int next);
  int addBranch(std::string branch, bool on_value, std::vector<std::pair<std::string, int>> on);

  // The nodes reachable from `from` (default: the root), renumbered
  // children first, with `from` the root.
  Plan compacted(int from = -1) const;

  // Counts over the plan read as a tree (shared subplans counted per use).
  PlanShape shape() const;

  // Per node, the edges into it from the nodes reachable from the root
  // (the root counts one more): a node with more than one heads a subplan
  // several branches share.
  std::vector<int> uses() const;

  // The cost with `action_cost(node)` per action node (non-negative). An
  // outcome of a branch node has the chance `probability(node, label)`,
  // normalised over the node's outcomes; without it, or where a node's
  // chances sum to 0, every outcome is as likely.
  PlanCost cost(const std::function<double(int node)>& action_cost,
                const std::function<double(int node, const std::string& label)>& probability = {}) const;

  // {"root": N, "nodes": [...]} — see api/schemas/plan.schema.json.
  nlohmann::ordered_json toJson() const;
  // Indented text in the style of the KVP paper's Figure 6.
  std::string toText() const;
  // Graphviz DOT.
  std::string toDot() const;

  // Reads toJson's format, or a whole plan response that has it under "plan".
  // Throws kvp::ValidationError naming the JSON path of the first problem
  // (e.g. "nodes[3].next: refers to node 17, but there are 9 nodes").
  static Plan fromJson(std::string_view text, const std::string& file = "");
};

}  // namespace kvp::knowledge
