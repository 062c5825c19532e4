#pragma once
// The ground task: every atom and function instance a task can mention gets
// an index, actions are instantiated with their preconditions compiled to
// ground conditions (static facts folded away), and knowledge states are flat
// bitsets over those indices. This is what the searches run on.
//
// Inference (docs/language.md, "Inference rules") is applied whenever a state
// changes, so that every state the search sees is closed under it:
//  R1  Kx: one literal of an exclusive-or known true  -> the others known false.
//  R2  Kx: all literals but one known false           -> the last known true.
//  R3  Kx: every literal known false                  -> the state is inconsistent.
//  R4  K(p) or K(!p)                                  -> Kw(p)      (at query time)
//  R5  K(f = c)                                       -> Kv(f)      (at query time)
//  R6  LCW(p(..)) and p(c) not known true             -> K(!p(c))   (at query time)
//  R7  an atom that becomes known leaves Kw; a function whose value becomes
//      known leaves Kv (normal form, so equal knowledge hashes equal).

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/timing.h"
#include "knowledge/domain.h"
#include "knowledge/extern.h"

namespace kvp::knowledge {

// A term after substitution: a constant, or a ground function instance whose
// value is looked up in the state.
struct GroundTerm {
  bool is_fn = false;
  int id = 0;  // constant or ground function index
  bool operator==(const GroundTerm&) const = default;
};

// A compiled query. Children live in the owning GroundCondition's arena.
struct CondNode {
  enum class Op : std::uint8_t {
    kTrue,
    kFalse,
    kPos,      // K(p)                 a = atom
    kNeg,      // K(!p)                a = atom
    kWhether,  // Kw(p)                a = atom
    kPosDyn,
    kNegDyn,
    kWhetherDyn,  // the same, a = dynamic atom (args hold function terms)
    kValue,       // Kv(f)                a = fn
    kEq,          // K(t1 = t2)           t1, t2
    kNeq,         // K(t1 != t2)
    kExtern,      // extern call          a = call index
    kNot,
    kAnd,
    kOr,  // children [first, first + count) in the arena
  };
  Op op = Op::kTrue;
  int a = 0;
  GroundTerm t1, t2;
  int first = 0, count = 0;
};

struct GroundCondition {
  std::vector<CondNode> nodes;  // nodes[root] is the query; children indexed
  int root = 0;
  bool isTrue() const { return nodes[root].op == CondNode::Op::kTrue; }
  bool isFalse() const { return nodes[root].op == CondNode::Op::kFalse; }
};

struct GroundEffect {
  enum class Kind : std::uint8_t {
    kAddPos,
    kAddNeg,
    kDelPos,
    kDelNeg,  // Kf literals; a = atom (or dynamic atom when dyn)
    kAddWhether,
    kDelWhether,  // a = atom
    kAssign,
    kUnassign,  // a = fn, value
    kAddValue,
    kDelValue,  // a = fn
    kAddXor,    // a = clause index (task.clauses)
    kAddLcw,
    kDelLcw,  // a = pattern index
    kWhen,    // condition, body
  };
  Kind kind = Kind::kAddPos;
  bool dyn = false;
  int a = 0;
  GroundTerm value;
  GroundCondition condition;
  std::vector<GroundEffect> body;
};

struct GroundAction {
  int schema = 0;
  std::vector<int> args;  // constants
  GroundCondition pre;
  // A necessary condition checked before `pre` (the successor generator's
  // quick reject): K(atom) when quick_atom >= 0, K(fn = value) when quick_fn >= 0.
  int quick_atom = -1;
  int quick_fn = -1, quick_value = -1;
  std::vector<GroundEffect> effects;
  bool sensing = false;  // adds to Kw or Kv
};

// A literal of a Kx clause: atom * 2 + (negative ? 1 : 0).
using Lit = std::int32_t;
inline Lit makeLit(int atom, bool negative) { return atom * 2 + (negative ? 1 : 0); }
inline int litAtom(Lit l) { return l >> 1; }
inline bool litNegative(Lit l) { return (l & 1) != 0; }

// A knowledge state. Bitsets are laid out in one word array:
// [Kf positive | Kf negative | Kw | Kv | LCW], followed by function values and
// the open exclusive-or clauses (sorted, so equal knowledge compares equal).
struct KState {
  std::vector<std::uint64_t> bits;
  std::vector<std::int32_t> values;  // per ground function: constant, or -1 unknown
  std::vector<int> xors;             // indices of open Kx clauses, sorted
  std::size_t hash = 0;

  bool operator==(const KState& o) const {
    return hash == o.hash && bits == o.bits && values == o.values && xors == o.xors;
  }
  std::size_t bytes() const { return bits.size() * 8 + values.size() * 4 + xors.size() * 4 + sizeof(KState); }
};

struct KStateHash {
  std::size_t operator()(const KState& s) const { return s.hash; }
};

// What the planner may branch on in a state.
struct BranchPoint {
  bool on_value = false;  // false: Kw atom (outcomes true/false); true: Kv function (one per value)
  int id = 0;             // atom or ground function
};

// The part of a knowledge state a piece of plan can read or write: atoms,
// ground functions and LCW patterns. It is closed, so that nothing outside
// it can change anything inside: with one atom of a clause it holds them
// all, with an atom every LCW pattern covering it, with a pattern every atom
// it covers, and with an atom read through function values every instance
// of its predicate. Two states that agree on a subplan's footprint run it
// alike, so it is valid from both or from neither; this is what lets a
// plan share a subplan between states that differ only in what the rest of
// the plan never looks at (docs/language.md, "Shared subplans").
//
// Knowledge is compared as queries see it: an atom known false explicitly
// and one known false through an LCW pattern agree, except for the atoms in
// `exact` (covered by a pattern the plan deletes, after which only the
// explicit knowledge remains).
//
// The goal is taken apart: a subplan that reaches the goal needs every
// conjunct of it to hold at its leaves, but a conjunct whose facts the rest
// of the footprint never touches (a bottle already in the dishwasher) keeps
// the value it has at the start, so it need only hold there; the others
// join the footprint (GroundTask::close).
struct Footprint {
  std::vector<std::uint64_t> atoms, fns, lcw, exact;
  bool reaches_goal = false;     // some leaf of the subplan checks the goal
  bool closed = false;           // close() has sorted the goal's conjuncts
  std::vector<int> goal_checks;  // after close(): goal condition nodes that need only hold at the start
  bool operator==(const Footprint&) const = default;
  void unite(const Footprint& other);
  std::size_t hash() const;
};

struct GroundingOptions {
  // Answer extern calls whose arguments are all constants while grounding,
  // so that actions they rule out are never generated. Each ground call is
  // still made at most once; off, calls are made lazily during search.
  bool eager_externs = true;
};

namespace detail {
class Grounder;  // grounding.cpp
}

// The grounded task, immutable once built: atoms and function instances
// with their indices, the ground actions, goal and initial state, the
// clauses and LCW patterns, the state layout and the static relevance. One
// model serves any number of queries (GroundTask) at once, on any threads
// (the Model/Data split of kinematics::RobotModel); it refers to the Domain
// and Problem it was grounded from, which must outlive it.
struct GroundModel {
  GroundModel(const Domain& d, const Problem& p, GroundingOptions o) : domain(d), problem(p), options(o) {}

  const Domain& domain;
  const Problem& problem;
  GroundingOptions options;

  // Atoms and ground functions: key = symbol index followed by constant args.
  std::vector<std::vector<int>> atoms, fns;
  std::unordered_map<std::string, int> atom_index, fn_index;  // by detail::groundKey
  std::vector<std::vector<int>> fn_values;                    // per function: the constants it may take
  // An atom whose arguments include function terms, resolved per state.
  struct DynAtom {
    int predicate;
    std::vector<GroundTerm> args;
  };
  std::vector<DynAtom> dyn_atoms;
  // An extern call of a precondition; its arguments may be function terms.
  struct ExternCall {
    int extern_id;
    std::vector<GroundTerm> args;
  };
  std::vector<ExternCall> calls;

  // An exclusive-or clause (Kx: exactly one literal holds), or, with
  // `exclusive` false, an at-least-one clause (from PDDL's `or` in :init),
  // for which R1 does not apply: R2 and R3 do.
  struct Clause {
    std::vector<Lit> lits;
    bool exclusive = true;
  };
  std::vector<Clause> clauses;
  std::vector<std::vector<int>> lcw_patterns;         // predicate, then constant or -1 per arg
  std::vector<std::vector<int>> atom_lcw;             // per atom: patterns that cover it
  std::vector<std::vector<int>> atom_clauses;         // per atom: clauses that mention it
  std::vector<std::vector<int>> lcw_atoms;            // per LCW pattern: the atoms it covers
  std::vector<std::vector<std::uint64_t>> lcw_cover;  // the same as an atom bitset
  std::vector<std::vector<int>> predicate_atoms;      // per predicate: its atoms
  // The goal's conjuncts (nodes of goal) and what each reads, closed.
  std::vector<std::pair<int, Footprint>> goal_parts;

  std::vector<GroundAction> actions;
  std::unordered_map<std::string, int> action_index;  // schema name + groundKey(args)
  GroundCondition goal;
  KState initial;
  bool initial_consistent = true;
  // State layout: the word offset of each Region in KState::bits.
  std::size_t region_offset[5] = {0, 0, 0, 0, 0};
  std::size_t words_per_region_atoms = 0, words_fn = 0, words_lcw = 0;
  std::vector<bool> finite_fn;

  std::vector<int> relevance, atom_relevance, fn_relevance;
  // Regression distances to the goal's conjuncts one by one (goal_parts
  // order), for a search that works on one conjunct at a time; empty when
  // the goal has one conjunct or more than 64.
  struct Distances {
    std::vector<int> actions, atoms, fns;
    // What a search focused on this conjunct may sense and branch on: the
    // facts the conjunct reads, and those the actions achieving them read.
    std::vector<char> sense_atoms, sense_fns;
  };
  std::vector<Distances> part_relevance;
};

class GroundTask {
 public:
  // Grounds `domain`/`problem`. `externs` answers extern calls (may be null
  // when the domain declares none); it must outlive the task. Timing and
  // extern counters go to `timing` (may be null). Throws TypeError for an
  // extern the registry does not provide, UnsupportedError for constructs
  // outside what grounding handles.
  GroundTask(const Domain& domain, const Problem& problem, ExternRegistry* externs = nullptr,
             TimingRegistry* timing = nullptr, GroundingOptions options = {});
  // A new query on a model grounded before (by another task, possibly on
  // another thread): its own extern cache and counters, answers from
  // `externs`, which must answer as the registry the model was grounded
  // with did (eager externs are folded into the model).
  GroundTask(std::shared_ptr<const GroundModel> model, ExternRegistry* externs, TimingRegistry* timing = nullptr);
  ~GroundTask();
  GroundTask(const GroundTask&) = delete;
  GroundTask& operator=(const GroundTask&) = delete;

  const Domain& domain() const { return m_->domain; }
  const Problem& problem() const { return m_->problem; }
  const std::shared_ptr<const GroundModel>& model() const { return model_; }

  int numAtoms() const { return static_cast<int>(m_->atoms.size()); }
  int numFunctions() const { return static_cast<int>(m_->fns.size()); }
  const std::vector<GroundAction>& actions() const { return m_->actions; }
  const GroundCondition& goal() const { return m_->goal; }
  const KState& initial() const { return m_->initial; }
  // False when the initial knowledge already contradicts its Kx clauses.
  bool initialConsistent() const { return m_->initial_consistent; }

  std::string atomName(int atom) const;
  std::string functionName(int fn) const;
  std::string actionName(const GroundAction& a) const;  // "pickUp(robotleft, bottle0, l0)"
  std::string constantName(int c) const { return m_->domain.constants[c].name; }
  // The constants a function's value may take (its value type's constants).
  const std::vector<int>& valuesOf(int fn) const { return m_->fn_values[fn]; }

  // Index lookups for plans read back from JSON; -1 if unknown.
  int findAtom(const std::string& predicate, const std::vector<int>& args) const;
  int findFunction(const std::string& function, const std::vector<int>& args) const;
  int findGroundAction(const std::string& name, const std::vector<int>& args) const;
  // An action instance for any (schema, args), even one grounding dropped as
  // never applicable (its precondition then compiles to false).
  GroundAction instantiate(int schema, const std::vector<int>& args) const;

  // --- queries and updates on states -------------------------------------
  bool holds(const GroundCondition& c, const KState& s) const;
  // Whether `a`'s precondition holds in `s` (the quick reject, then the condition).
  bool applicable(const GroundAction& a, const KState& s) const {
    if (a.quick_atom >= 0 && !bit(s, kPos, a.quick_atom)) return false;
    if (a.quick_fn >= 0 && s.values[a.quick_fn] != a.quick_value) return false;
    return holds(a.pre, s);
  }
  // One node of a condition (heuristics evaluate extern leaves this way).
  bool holdsNode(const GroundCondition& c, int node, const KState& s) const { return eval(c, node, s); }
  // True if the extern call's arguments are all constants (its answer is static).
  bool externIsStatic(int call) const {
    for (const auto& g : m_->calls[call].args) {
      if (g.is_fn) return false;
    }
    return true;
  }
  // For a cached extern call on function values: every assignment of values
  // to its function arguments, as (function, value) pairs in argument order,
  // under which the call answers true (the heuristic's relaxed cost of the
  // call). Computed on first use through the extern cache. nullptr for a
  // static or uncached call, or one with more than kMaxExternAssignments
  // combinations (treat it optimistically).
  using ExternAssignment = std::vector<std::pair<int, int>>;
  const std::vector<ExternAssignment>* externAssignments(int call) const;
  int numExternCalls() const { return static_cast<int>(m_->calls.size()); }
  static constexpr std::size_t kMaxExternAssignments = 4096;
  // LCW patterns covering an atom.
  const std::vector<int>& lcwCovering(int atom) const { return m_->atom_lcw[atom]; }
  int numLcwPatterns() const { return static_cast<int>(m_->lcw_patterns.size()); }
  bool lcwActive(const KState& s, int pattern) const { return bit(s, kLcwBits, pattern); }
  bool valueKnownWhether(const KState& s, int fn) const { return bit(s, kValueBits, fn); }
  bool isGoal(const KState& s) const { return holds(m_->goal, s); }
  bool knownTrue(const KState& s, int atom) const { return bit(s, kPos, atom); }
  bool knownFalse(const KState& s, int atom) const;
  bool knownWhether(const KState& s, int atom) const {
    return bit(s, kWhetherBits, atom) || knownTrue(s, atom) || knownFalse(s, atom);
  }
  int value(const KState& s, int fn) const { return s.values[fn]; }

  // The state after `a` in `s` (the caller checked its precondition).
  // Returns false if the result is inconsistent (rule R3).
  bool apply(const GroundAction& a, const KState& s, KState& out) const;
  // Branch points of `s`: Kw atoms not known, Kv functions of finite type
  // without a known value. In index order.
  void branchPoints(const KState& s, std::vector<BranchPoint>& out) const;
  // The outcomes of branching: (label, child) for each consistent outcome.
  // Labels are "true"/"false" or the value constant's name.
  void branchOutcomes(const KState& s, const BranchPoint& b, std::vector<std::pair<std::string, KState>>& out) const;
  std::string branchLabel(const BranchPoint& b) const { return b.on_value ? functionName(b.id) : atomName(b.id); }

  // --- footprints (see Footprint) ------------------------------------------
  Footprint emptyFootprint() const;
  // Adds what `a` reads (precondition, effect conditions, values it uses)
  // and writes.
  void touch(const GroundAction& a, Footprint& f) const;
  // Notes that the subplan reaches the goal (close() adds what it reads).
  void touchGoal(Footprint& f) const;
  // Adds what branching on `b` reads and writes.
  void touch(const BranchPoint& b, Footprint& f) const;
  // The footprint of a whole subplan: each goal conjunct whose facts are
  // linked to the footprint joins it (to a fixed point); the others become
  // goal_checks.
  Footprint close(const Footprint& f) const;
  // Whether `a` and `b` hold the same knowledge of everything in `f` and
  // both satisfy its goal_checks (`f` is closed first if it is not).
  bool agreeOn(const KState& a, const KState& b, const Footprint& f) const;

  // A readable dump of a state's knowledge (tests, debugging).
  std::string describe(const KState& s) const;

  // Counters for the stats: extern calls answered by the registry and from the cache.
  std::int64_t externCalls() const { return extern_calls_; }
  std::int64_t externCacheHits() const { return extern_hits_; }
  std::vector<std::pair<std::string, std::pair<std::int64_t, std::int64_t>>> externCountsByName() const;

  // Static relevance: for each ground action, its regression distance to the
  // goal (0 = achieves a goal fact); a large value if it can never matter.
  const std::vector<int>& relevance() const { return m_->relevance; }
  // Relevance of branching on an atom / function (distance of its facts).
  int atomRelevance(int atom) const { return m_->atom_relevance[atom]; }
  int functionRelevance(int fn) const { return m_->fn_relevance[fn]; }
  // The goal's conjuncts (the leaves of the and-tree at its root), in order.
  int numGoalParts() const { return static_cast<int>(m_->goal_parts.size()); }
  bool goalPartHolds(int part, const KState& s) const { return eval(m_->goal, m_->goal_parts[part].first, s); }
  // The first goal conjunct that does not hold in `s`, or -1.
  int firstOpenGoalPart(const KState& s) const {
    for (int k = 0; k < numGoalParts(); ++k) {
      if (!goalPartHolds(k, s)) return k;
    }
    return -1;
  }
  // Whether a search focused on goal conjunct `part` may take `a`: a
  // sensing action only when it senses what the conjunct needs (its sense
  // facts), any other action when it is relevant to the conjunct.
  bool inFocus(int part, int action) const;
  bool inFocus(int part, const BranchPoint& b) const {
    const GroundModel::Distances& d = m_->part_relevance[part];
    return b.on_value ? d.sense_fns[b.id] != 0 : d.sense_atoms[b.id] != 0;
  }
  // Whether partRelevance is known (2 to 64 conjuncts).
  bool canFocus() const { return !m_->part_relevance.empty(); }
  // The relevance of actions, atoms and functions to goal conjunct `part` alone.
  const GroundModel::Distances& partRelevance(int part) const { return m_->part_relevance[part]; }
  static constexpr int kIrrelevant = 1 << 20;

  // --- layout ---------------------------------------------------------------
  enum Region { kPos = 0, kNegBits = 1, kWhetherBits = 2, kValueBits = 3, kLcwBits = 4 };
  using Clause = GroundModel::Clause;
  const std::vector<Clause>& clauses() const { return m_->clauses; }
  void finishState(KState& s) const { rehash(s); }

 private:
  friend class detail::Grounder;

  bool bit(const KState& s, Region r, int i) const {
    std::size_t w = m_->region_offset[r] + static_cast<std::size_t>(i >> 6);
    return (s.bits[w] >> (i & 63)) & 1u;
  }
  void setBit(KState& s, Region r, int i, bool on) const {
    std::size_t w = m_->region_offset[r] + static_cast<std::size_t>(i >> 6);
    std::uint64_t m = std::uint64_t{1} << (i & 63);
    s.bits[w] = on ? (s.bits[w] | m) : (s.bits[w] & ~m);
  }
  bool eval(const GroundCondition& c, int node, const KState& s) const;
  bool resolve(const GroundTerm& t, const KState& s, int& constant) const;
  int resolveDyn(int dyn, const KState& s) const;
  bool callExtern(int call, const KState& s) const;
  // Answers a call on constants through the cache (counts calls and hits).
  bool callExternOn(int extern_id, const std::vector<int>& args) const;
  // Closes `s` under R1-R3 and R7; false if inconsistent.
  bool infer(KState& s) const;
  void rehash(KState& s) const;
  void collectEffects(const std::vector<GroundEffect>& effects, const KState& pre,
                      std::vector<const GroundEffect*>& out) const;
  void markAtom(Footprint& f, int atom) const;
  void markPattern(Footprint& f, int pattern) const;
  void markDyn(Footprint& f, int dyn) const;
  void markTerm(Footprint& f, const GroundTerm& t) const;
  void touchCondition(const GroundCondition& c, Footprint& f) const;
  void touchConditionNode(const GroundCondition& c, int node, Footprint& f) const;
  void touchEffects(const std::vector<GroundEffect>& effects, Footprint& f) const;
  // Splits the goal into the model's goal_parts (grounding).
  void splitGoal(GroundModel& m) const;
  // Sets up the per-query extern counters and timing slots.
  void startQuery();

  // The model, shared; m_ is model_.get().
  std::shared_ptr<const GroundModel> model_;
  const GroundModel* m_ = nullptr;

  // --- per query ------------------------------------------------------------
  ExternRegistry* externs_;
  TimingRegistry* timing_;
  mutable std::vector<std::unique_ptr<std::vector<ExternAssignment>>> assignments_;  // per call, lazily
  mutable std::vector<char> assignments_done_;
  struct IntsHash {
    std::size_t operator()(const std::vector<int>& v) const;
  };
  mutable std::unordered_map<std::vector<int>, bool, IntsHash> extern_cache_;  // key: extern id, constant args
  struct PackedHash {
    std::size_t operator()(std::uint64_t key) const { return static_cast<std::size_t>(key * 0x9e3779b97f4a7c15ULL); }
  };
  mutable std::unordered_map<std::uint64_t, bool, PackedHash> extern_packed_;  // the same, packed (callExternOn)
  mutable std::int64_t extern_calls_ = 0, extern_hits_ = 0;
  mutable std::vector<std::pair<std::int64_t, std::int64_t>> extern_counts_;  // per extern: calls, hits
  std::vector<TimingRegistry::Slot*> extern_slots_;
};

}  // namespace kvp::knowledge
