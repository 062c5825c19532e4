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
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "knowledge/heuristics/evaluator.h"
#include "knowledge/task.h"

namespace kvp::knowledge {

class RelaxedPlanHeuristic final : public Evaluator {
 public:
  // How the costs of facts are worked out (the same costs either way; see
  // factCosts()).
  enum class Propagation {
    kCheapestFirst,  // facts settled cheapest first, each operator evaluated when it can get cheaper
    kSweep,          // every operator again until nothing changes (the reference, for tests)
  };
  explicit RelaxedPlanHeuristic(const GroundTask& task, Propagation propagation = Propagation::kCheapestFirst);

  // Estimated number of actions to the goal from `s`, or kDeadEnd.
  int evaluate(const KState& s) override;
  // After evaluate(): whether a ground action is in the relaxed plan found
  // (FF's "helpful" actions, used to break ties).
  bool preferred(int action) const override { return used_[action] != 0; }
  // After evaluate(): each knowledge fact's relaxed cost (kDeadEnd: not
  // reached), the same with either propagation. The relaxed plan is the
  // same too, except where exclusive-or rules tie as achievers of a fact:
  // of those the first that came is kept.
  const std::vector<int>& factCosts() const { return cost_; }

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
  std::vector<int> eq_base_;                                       // per function: first K(f = c) fact
  std::vector<std::vector<int>> eq_index_;                         // per function: constant -> offset or -1
  void nodeFacts(const CondNode& n, std::vector<int>& out) const;  // a leaf's (kAnd, kOr: none)

  // Whether an atom's / function's knowledge can be lost by some action; a
  // known fact that cannot be lost is not made "both ways" by sensing it again.
  std::vector<char> atom_forgettable_, fn_forgettable_;
  std::vector<char> branchable_atom_, branchable_fn_;

  // An operator's precondition as a sum of conjuncts (a fact of pre_facts,
  // or a top-level conjunct of pre or cond), each shared by the operators
  // whose conditions have the same one (handsClear(r, armAt(r), s,
  // armAt(s)) in every move of r): only a conjunct that reads a fact that
  // settles can get cheaper. A conjunct `needs` a fact when every way of
  // making it true reads one: an operator is infinite until each such
  // conjunct of it has a fact settled. One that reads no fact costs the
  // same in every state unless it calls an extern: when that is infinite,
  // its operators are dead.
  struct Conjunct {
    const GroundCondition* cond = nullptr;  // null: the fact `node`
    int node = 0;
    bool needs = false;
    // Reads no fact and calls no extern (an uncached one, with constant
    // arguments, may answer otherwise each time): its cost is fixed.
    bool fixed = false;
  };
  void addConjuncts(int op, const GroundCondition& c, int node, std::map<std::vector<int>, int>& ids);
  void addConjunct(int op, const Conjunct& k, const std::vector<int>& key, const std::vector<int>& facts,
                   std::map<std::vector<int>, int>& ids);
  void subtreeKey(const GroundCondition& c, int node, std::vector<int>& key) const;
  bool needsFact(const GroundCondition& c, int node) const;
  bool callsExtern(const GroundCondition& c, int node) const;
  void subtreeFacts(const GroundCondition& c, int node, std::vector<int>& out) const;
  int conjunctCost(const Conjunct& k, const KState& s) const;
  int opCost(int op) const;  // the sum of its conjuncts' costs
  void set(int fact, int cost, int achiever);
  bool prefer(int achiever, int than) const;
  void settle(int fact, int cost, const KState& s);
  void propagate();
  // Operator op's cost from its conjuncts', and its effects set when that is
  // cheaper than before (or `again`: whatever it is, for copies of values
  // that got cheaper).
  void update(int op, bool again);
  void sweep(const KState& s);

  Propagation propagation_;
  std::vector<Op> ops_;
  std::vector<Conjunct> conjuncts_;
  std::vector<std::vector<int>> conjunct_ops_;    // per conjunct: the operators it is in (once per use)
  std::vector<int> op_terms_, op_terms_begin_;    // per operator: its conjuncts
  std::vector<int> op_needs_;                     // per operator: its conjuncts that need a fact
  std::vector<std::vector<int>> fact_conjuncts_;  // fact -> conjuncts that read it
  std::vector<std::vector<int>> fact_copy_ops_;   // fact -> operators that copy its value
  std::vector<char> dead_;                        // per operator; worked out at the first evaluation
  std::vector<int> fixed_cost_;                   // per fixed conjunct: its cost
  bool dead_known_ = false;

  std::vector<int> cost_;
  std::vector<int> achiever_;
  std::vector<char> marked_;
  std::vector<char> used_;  // per ground action: in the relaxed plan found
  // evaluate(): facts by cost (each settled once, cheapest first), whether a
  // fact is settled, each operator's cost and each conjunct's, each
  // operator's conjuncts that need a fact and have none settled yet, and
  // which conjuncts have one.
  static constexpr int kBuckets = 4096;  // costs below: buckets; from there on: a heap
  std::vector<std::vector<int>> buckets_;
  std::vector<std::pair<int, int>> dear_;  // (cost, fact), a min-heap
  std::vector<char> settled_;
  std::vector<int> op_cost_;
  std::vector<int> conjunct_cost_;
  std::vector<int> waiting_;
  std::vector<char> reached_;
  std::vector<int> work_;  // facts whose free derivations are still to be made
};

}  // namespace kvp::knowledge
