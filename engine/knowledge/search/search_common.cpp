#include "knowledge/search/search_common.h"

#include <algorithm>

#include "core/error.h"

namespace kvp::knowledge {

namespace detail {

Plan SolutionGraph::toPlan(const GroundTask& task, int root) const {
  Plan plan;
  std::unordered_map<int, int> mapped;
  // Iterative post-order so that deep plans do not exhaust the stack.
  std::vector<std::pair<int, bool>> stack{{root, false}};
  while (!stack.empty()) {
    auto [i, children_done] = stack.back();
    stack.pop_back();
    if (mapped.count(i)) continue;
    const SolutionNode& n = nodes_[i];
    if (!children_done) {
      stack.push_back({i, true});
      if (n.kind == SolutionNode::Kind::kAction) stack.push_back({n.next, false});
      for (const auto& [label, child] : n.on) stack.push_back({child, false});
      continue;
    }
    int out = -1;
    switch (n.kind) {
      case SolutionNode::Kind::kDone: out = plan.addDone(); break;
      case SolutionNode::Kind::kAction: {
        const GroundAction& a = task.actions()[n.action];
        std::vector<std::string> args;
        for (int c : a.args) args.push_back(task.constantName(c));
        out = plan.addAction(task.domain().actions[a.schema].name, std::move(args), mapped.at(n.next));
        break;
      }
      case SolutionNode::Kind::kBranch: {
        std::vector<std::pair<std::string, int>> on;
        for (const auto& [label, child] : n.on) on.emplace_back(label, mapped.at(child));
        out = plan.addBranch(task.branchLabel(n.branch), n.branch.on_value, std::move(on));
        break;
      }
    }
    mapped[i] = out;
  }
  plan.root = mapped.at(root);
  return plan;
}

void connectors(const GroundTask& task, const KState& s, std::vector<Connector>& out, SearchStats& stats,
                bool eager_branching, bool focus) {
  out.clear();
  const int part = focus && task.canFocus() ? task.firstOpenGoalPart(s) : -1;
  const GroundModel::Distances* in_focus = part >= 0 ? &task.partRelevance(part) : nullptr;
  thread_local std::vector<BranchPoint> points;
  task.branchPoints(s, points);
  for (const BranchPoint& b : points) {
    if (in_focus && !task.inFocus(part, b)) continue;
    int rel = b.on_value ? task.functionRelevance(b.id) : task.atomRelevance(b.id);
    if (rel >= GroundTask::kIrrelevant) continue;
    Connector c;
    c.is_branch = true;
    c.branch = b;
    c.priority = rel;
    task.branchOutcomes(s, b, c.children);
    stats.generated += static_cast<std::int64_t>(c.children.size());
    if (c.children.empty()) continue;  // cannot happen in a consistent state
    out.push_back(std::move(c));
  }
  if (eager_branching && !out.empty()) {
    auto best = std::min_element(out.begin(), out.end(),
                                 [](const Connector& a, const Connector& b) { return a.priority < b.priority; });
    Connector only = std::move(*best);
    out.clear();
    out.push_back(std::move(only));
    return;
  }
  const auto& actions = task.actions();
  // Focused, only sensing is restricted to what the conjunct needs; the
  // other actions are ordered as for the whole goal.
  const auto& relevance = task.relevance();
  KState next;
  for (int i = 0; i < static_cast<int>(actions.size()); ++i) {
    if (relevance[i] >= GroundTask::kIrrelevant) continue;
    if (in_focus && actions[i].sensing && !task.inFocus(part, i)) continue;
    if (!task.applicable(actions[i], s)) continue;
    ++stats.generated;
    if (!task.apply(actions[i], s, next)) continue;
    if (next == s) continue;
    Connector c;
    c.action = i;
    c.priority = relevance[i];
    c.children.emplace_back(std::string(), std::move(next));
    out.push_back(std::move(c));
  }
  std::stable_sort(out.begin(), out.end(), [](const Connector& a, const Connector& b) {
    if (a.priority != b.priority) return a.priority < b.priority;
    return a.is_branch && !b.is_branch;
  });
}

}  // namespace detail
}  // namespace kvp::knowledge
