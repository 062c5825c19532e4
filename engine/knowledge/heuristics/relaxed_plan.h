#pragma once
// The relaxed-plan heuristic at the knowledge level (an FF-style heuristic
// over knowledge facts rather than world facts).
//
// Facts: K(p), K(!p), Kw(p), Kv(f), K(f = c) and active LCW patterns. The
// relaxation ignores deletes and negated queries, lets every Kw(p) yield both
// K(p) and K(!p) and every Kv(f) every K(f = c) at no cost (branching is
// free), and applies the exclusive-or and LCW rules as zero-cost operators.
// It over-approximates what can become known, so an infinite value proves
// that no plan exists from the state (safe pruning); the finite value — the
// number of actions in a relaxed plan — guides best-first search.

#include <cstdint>
#include <memory>
#include <vector>

#include "knowledge/heuristics/evaluator.h"
#include "knowledge/task.h"

namespace kvp::knowledge {

class RelaxedPlanHeuristic final : public Evaluator {
 public:
  explicit RelaxedPlanHeuristic(const GroundTask& task);

  // Estimated number of actions to the goal from `s`, or kDeadEnd.
  int evaluate(const KState& s) override;
  // After evaluate(): whether a ground action is in the relaxed plan found
  // (FF's "helpful" actions, used to break ties).
  bool preferred(int action) const override { return used_[action] != 0; }

 private:
  struct Op {
    const GroundCondition* pre = nullptr;   // action precondition
    const GroundCondition* cond = nullptr;  // condition of a conditional effect (or null)
    std::vector<int> pre_facts;             // extra fact preconditions (free operators)
    std::vector<int> adds;
    std::vector<std::pair<int, int>> copies;  // (from fact, to fact): value copies f := g
    int action = -1;                          // -1 for free (zero-cost) operators
  };

  int factPos(int a) const { return a; }
  int factNeg(int a) const { return atoms_ + a; }
  int factWhether(int a) const { return 2 * atoms_ + a; }
  int factValue(int f) const { return 3 * atoms_ + f; }
  int factEq(int f, int c) const;
  int factLcw(int p) const { return lcw_base_ + p; }

  void addEffects(const std::vector<GroundEffect>& effects, int action, const GroundCondition* pre,
                  const GroundCondition* cond);
  int condCost(const GroundCondition& c, int node, const KState& s) const;
  void markNeeded(const GroundCondition& c, int node, const KState& s, std::vector<int>& stack) const;
  int leafFacts(const CondNode& n, const KState& s, std::vector<int>& facts) const;
  // An extern call on function values, relaxed: the K(f = v) facts of each
  // assignment that makes it true (`stride` facts each), grouped by the
  // first one (facts[g] followed by each stride-1 run of groups[g]); or
  // optimistic (free) when it is true whatever the values or too large to list.
  struct ExternFacts {
    bool optimistic = false;
    int stride = 0;
    std::vector<int> facts;
    std::vector<std::vector<int>> groups;
    std::vector<int> all_fns;  // the function of each position
    // The last answer of this evaluation, and the versions it was for.
    mutable std::uint64_t cached_evaluation = 0, cached_stamp = 0;
    mutable int cached_cost = 0;
  };
  const ExternFacts* externFacts(int call) const;
  // The cost of the cheapest assignment (sum of its facts' costs); its facts
  // go to `facts` when given.
  int cheapestAssignment(const ExternFacts& e, std::vector<int>* facts) const;
  int cheapestAssignmentNow(const ExternFacts& e, std::vector<int>* facts) const;
  std::vector<int> eq_fn_;                 // per fact: its function, for K(f = c) facts; else -1
  std::vector<std::uint64_t> fn_version_;  // per function: how often one of its values got cheaper
  std::uint64_t evaluation_ = 0;
  mutable std::vector<std::unique_ptr<ExternFacts>> extern_facts_;  // per extern call, lazily

  const GroundTask& task_;
  int atoms_ = 0, fns_ = 0, facts_ = 0, lcw_base_ = 0;
  std::vector<int> eq_base_;                // per function: first K(f = c) fact
  std::vector<std::vector<int>> eq_index_;  // per function: constant -> offset or -1
  void condFacts(const GroundCondition& c, std::vector<int>& out) const;

  // Whether an atom's / function's knowledge can be lost by some action; a
  // known fact that cannot be lost is not made "both ways" by sensing it again.
  std::vector<char> atom_forgettable_, fn_forgettable_;
  std::vector<char> branchable_atom_, branchable_fn_;

  std::vector<Op> ops_;
  std::vector<std::vector<int>> fact_ops_;  // fact -> operators whose cost depends on it
  std::vector<int> cost_;
  std::vector<int> achiever_;
  std::vector<char> marked_;
  std::vector<int> changed_;
  std::vector<char> used_;  // facts improved by the operator being applied
};

}  // namespace kvp::knowledge
