#include "knowledge/heuristics/relaxed_plan.h"

#include <algorithm>
#include <functional>
#include <map>

namespace kvp::knowledge {

namespace {
constexpr int kInf = RelaxedPlanHeuristic::kDeadEnd;
// Relaxed costs add up along the plan; a sum too large for an int stays
// finite (the largest cost below kInf) so that it never reads as a dead end.
int addCost(int a, int b) {
  if (a == kInf || b == kInf) return kInf;
  return static_cast<int>(std::min<long long>(static_cast<long long>(a) + b, kInf - 1));
}
constexpr int kInitial = -1;
// achiever_ < kDerivedBase encodes "derived for free from fact (kDerivedBase - a)".
constexpr int kDerivedBase = -3;
}  // namespace

int RelaxedPlanHeuristic::factEq(int f, int c) const {
  int off = eq_index_[f][c];
  return off < 0 ? -1 : eq_base_[f] + off;
}

RelaxedPlanHeuristic::RelaxedPlanHeuristic(const GroundTask& task, Propagation propagation)
    : task_(task), propagation_(propagation) {
  atoms_ = task.numAtoms();
  fns_ = task.numFunctions();
  int next = 3 * atoms_ + fns_;
  int constants = static_cast<int>(task.domain().constants.size());
  eq_base_.resize(fns_);
  eq_index_.assign(fns_, std::vector<int>(constants, -1));
  for (int f = 0; f < fns_; ++f) {
    eq_base_[f] = next;
    const auto& values = task.valuesOf(f);
    for (std::size_t i = 0; i < values.size(); ++i) eq_index_[f][values[i]] = static_cast<int>(i);
    next += static_cast<int>(values.size());
  }
  lcw_base_ = next;
  facts_ = next + task.numLcwPatterns();
  // The function of each K(f = c) fact, so that a cheaper value bumps its version.
  eq_fn_.assign(static_cast<std::size_t>(facts_), -1);
  for (int f = 0; f < fns_; ++f) {
    for (std::size_t i = 0; i < task.valuesOf(f).size(); ++i) eq_fn_[static_cast<std::size_t>(eq_base_[f]) + i] = f;
  }
  fn_version_.assign(fns_, 0);
  atom_forgettable_.assign(atoms_, 0);
  fn_forgettable_.assign(fns_, 0);
  std::function<void(const std::vector<GroundEffect>&)> forget = [&](const std::vector<GroundEffect>& effects) {
    using K = GroundEffect::Kind;
    for (const auto& e : effects) {
      if (e.kind == K::kDelPos || e.kind == K::kDelNeg) {
        if (e.dyn) {
          std::fill(atom_forgettable_.begin(), atom_forgettable_.end(), 1);
        } else {
          atom_forgettable_[e.a] = 1;
        }
      }
      if (e.kind == K::kUnassign || (e.kind == K::kAssign && e.value.is_fn)) fn_forgettable_[e.a] = 1;
      if (e.kind == K::kWhen) forget(e.body);
    }
  };
  for (int i = 0; i < static_cast<int>(task.actions().size()); ++i) {
    const GroundAction& a = task.actions()[i];
    addEffects(a.effects, i, &a.pre, nullptr);
    forget(a.effects);
  }
  // Exclusive-or knowledge as free operators (rules R1, R2).
  for (const auto& clause : task.clauses()) {
    auto truth = [&](Lit l, bool value) {
      bool positive = litNegative(l) ? !value : value;
      return positive ? factPos(litAtom(l)) : factNeg(litAtom(l));
    };
    for (Lit l : clause.lits) {
      Op r2;  // all others false -> l true
      for (Lit o : clause.lits) {
        if (o != l) r2.pre_facts.push_back(truth(o, false));
      }
      r2.adds.push_back(truth(l, true));
      ops_.push_back(std::move(r2));
      if (!clause.exclusive) continue;
      Op r1;  // l true -> others false
      r1.pre_facts.push_back(truth(l, true));
      for (Lit o : clause.lits) {
        if (o != l) r1.adds.push_back(truth(o, false));
      }
      ops_.push_back(std::move(r1));
    }
  }
  cost_.assign(facts_, kInf);
  achiever_.assign(facts_, kInitial);
  marked_.assign(facts_, 0);
  fact_copy_ops_.assign(facts_, {});
  fact_conjuncts_.assign(facts_, {});
  op_needs_.assign(ops_.size(), 0);
  std::map<std::vector<int>, int> ids;  // a conjunct's structure -> its index
  for (std::size_t i = 0; i < ops_.size(); ++i) {
    const int op = static_cast<int>(i);
    op_terms_begin_.push_back(static_cast<int>(op_terms_.size()));
    for (int f : ops_[i].pre_facts) addConjunct(op, {nullptr, f, true, false}, {-1, f}, {f}, ids);
    if (ops_[i].pre) addConjuncts(op, *ops_[i].pre, ops_[i].pre->root, ids);
    if (ops_[i].cond) addConjuncts(op, *ops_[i].cond, ops_[i].cond->root, ids);
    std::vector<int> sources;
    for (const auto& [from, to] : ops_[i].copies) sources.push_back(from);
    std::sort(sources.begin(), sources.end());
    sources.erase(std::unique(sources.begin(), sources.end()), sources.end());
    for (int f : sources) fact_copy_ops_[f].push_back(op);
  }
  op_terms_begin_.push_back(static_cast<int>(op_terms_.size()));
  settled_.assign(facts_, 0);
  op_cost_.assign(ops_.size(), kInf);
  conjunct_cost_.assign(conjuncts_.size(), kInf);
  dead_.assign(ops_.size(), 0);
}

// The top-level conjuncts of an operator's condition.
void RelaxedPlanHeuristic::addConjuncts(int op, const GroundCondition& c, int node,
                                        std::map<std::vector<int>, int>& ids) {
  const CondNode& n = c.nodes[node];
  if (n.op == CondNode::Op::kAnd) {
    for (int i = 0; i < n.count; ++i) addConjuncts(op, c, n.first + i, ids);
    return;
  }
  std::vector<int> facts, key;
  subtreeFacts(c, node, facts);
  subtreeKey(c, node, key);
  addConjunct(op, {&c, node, !facts.empty() && needsFact(c, node), facts.empty() && !callsExtern(c, node)}, key, facts,
              ids);
}

void RelaxedPlanHeuristic::addConjunct(int op, const Conjunct& k, const std::vector<int>& key,
                                       const std::vector<int>& facts, std::map<std::vector<int>, int>& ids) {
  auto [it, fresh] = ids.emplace(key, static_cast<int>(conjuncts_.size()));
  if (fresh) {
    conjuncts_.push_back(k);
    conjunct_ops_.emplace_back();
    std::vector<int> read;
    for (int f : facts)
      if (f >= 0) read.push_back(f);  // a value not in the function's type reads nothing
    std::sort(read.begin(), read.end());
    read.erase(std::unique(read.begin(), read.end()), read.end());
    for (int f : read) fact_conjuncts_[f].push_back(it->second);
  }
  conjunct_ops_[static_cast<std::size_t>(it->second)].push_back(op);
  op_terms_.push_back(it->second);
  op_needs_[static_cast<std::size_t>(op)] += k.needs;
}

// A subtree written out: the same key, the same relaxed cost.
void RelaxedPlanHeuristic::subtreeKey(const GroundCondition& c, int node, std::vector<int>& key) const {
  const CondNode& n = c.nodes[node];
  key.insert(key.end(), {static_cast<int>(n.op), n.a, n.t1.is_fn, n.t1.id, n.t2.is_fn, n.t2.id, n.count});
  if (n.op == CondNode::Op::kAnd || n.op == CondNode::Op::kOr)
    for (int i = 0; i < n.count; ++i) subtreeKey(c, n.first + i, key);
}

int RelaxedPlanHeuristic::conjunctCost(const Conjunct& k, const KState& s) const {
  return k.cond ? condCost(*k.cond, k.node, s) : cost_[k.node];
}

int RelaxedPlanHeuristic::opCost(int op) const {
  int sum = 0;
  for (int x = op_terms_begin_[op]; x < op_terms_begin_[op + 1] && sum != kInf; ++x)
    sum = addCost(sum, conjunct_cost_[op_terms_[x]]);
  return sum;
}

// Is the subtree's relaxed cost infinite while every fact it reads is? (It
// reads some, on every way of making it true.)
bool RelaxedPlanHeuristic::needsFact(const GroundCondition& c, int node) const {
  using Op = CondNode::Op;
  const CondNode& n = c.nodes[node];
  switch (n.op) {
    case Op::kAnd:
      for (int i = 0; i < n.count; ++i)
        if (needsFact(c, n.first + i)) return true;
      return false;
    case Op::kOr:
      for (int i = 0; i < n.count; ++i)
        if (!needsFact(c, n.first + i)) return false;
      return n.count > 0;
    default: {
      std::vector<int> facts;
      subtreeFacts(c, node, facts);
      return !facts.empty();
    }
  }
}

bool RelaxedPlanHeuristic::callsExtern(const GroundCondition& c, int node) const {
  const CondNode& n = c.nodes[node];
  if (n.op == CondNode::Op::kExtern) return true;
  if (n.op != CondNode::Op::kAnd && n.op != CondNode::Op::kOr) return false;
  for (int i = 0; i < n.count; ++i)
    if (callsExtern(c, n.first + i)) return true;
  return false;
}

void RelaxedPlanHeuristic::subtreeFacts(const GroundCondition& c, int node, std::vector<int>& out) const {
  const CondNode& n = c.nodes[node];
  if (n.op == CondNode::Op::kAnd || n.op == CondNode::Op::kOr) {
    for (int i = 0; i < n.count; ++i) subtreeFacts(c, n.first + i, out);
    return;
  }
  nodeFacts(n, out);
}

void RelaxedPlanHeuristic::nodeFacts(const CondNode& n, std::vector<int>& out) const {
  using Op = CondNode::Op;
  switch (n.op) {
    case Op::kPos: out.push_back(factPos(n.a)); break;
    case Op::kNeg: out.push_back(factNeg(n.a)); break;
    case Op::kWhether:
      out.push_back(factWhether(n.a));
      out.push_back(factPos(n.a));
      out.push_back(factNeg(n.a));
      break;
    case Op::kValue:
      out.push_back(factValue(n.a));
      for (int v : task_.valuesOf(n.a)) out.push_back(factEq(n.a, v));
      break;
    case Op::kExtern:
      if (!task_.externIsStatic(n.a)) {
        const ExternFacts* e = externFacts(n.a);
        if (!e->optimistic) {
          out.insert(out.end(), e->facts.begin(), e->facts.end());
          for (const auto& g : e->groups) out.insert(out.end(), g.begin(), g.end());
        }
      }
      break;
    case Op::kEq:
    case Op::kNeq:
      for (const GroundTerm* t : {&n.t1, &n.t2}) {
        if (!t->is_fn) continue;
        for (int v : task_.valuesOf(t->id)) out.push_back(factEq(t->id, v));
      }
      break;
    default: break;
  }
}

void RelaxedPlanHeuristic::addEffects(const std::vector<GroundEffect>& effects, int action, const GroundCondition* pre,
                                      const GroundCondition* cond) {
  using K = GroundEffect::Kind;
  Op op;
  op.pre = pre;
  op.cond = cond;
  op.action = action;
  for (const auto& e : effects) {
    switch (e.kind) {
      case K::kAddPos:
      case K::kAddNeg: {
        auto push = [&](int atom) { op.adds.push_back(e.kind == K::kAddPos ? factPos(atom) : factNeg(atom)); };
        if (!e.dyn) {
          push(e.a);
        } else {
          // Any instance the dynamic atom may resolve to (optimistic).
          for (int atom = 0; atom < atoms_; ++atom) push(atom);
        }
        break;
      }
      case K::kAddWhether: op.adds.push_back(factWhether(e.a)); break;
      case K::kAssign:
        if (!e.value.is_fn) {
          int fact = factEq(e.a, e.value.id);
          if (fact >= 0) op.adds.push_back(fact);
        } else {
          for (int c : task_.valuesOf(e.a)) {
            int from = factEq(e.value.id, c), to = factEq(e.a, c);
            if (from >= 0 && to >= 0) op.copies.emplace_back(from, to);
          }
        }
        break;
      case K::kAddValue: op.adds.push_back(factValue(e.a)); break;
      case K::kAddLcw: op.adds.push_back(factLcw(e.a)); break;
      case K::kWhen: addEffects(e.body, action, pre, &e.condition); break;
      default: break;  // deletes are ignored; Kx additions only restrict
    }
  }
  if (!op.adds.empty() || !op.copies.empty()) ops_.push_back(std::move(op));
}

int RelaxedPlanHeuristic::leafFacts(const CondNode& n, const KState& s, std::vector<int>& facts) const {
  using Op = CondNode::Op;
  (void)s;
  facts.clear();
  auto eqCost = [&](const GroundTerm& a, const GroundTerm& b, bool equal) {
    if (a.is_fn && !b.is_fn) {
      if (equal) {
        int f = factEq(a.id, b.id);
        if (f < 0) return kInf;
        facts.push_back(f);
        return cost_[f];
      }
      int best = kInf, best_fact = -1;
      for (int c : task_.valuesOf(a.id)) {
        if (c == b.id) continue;
        int f = factEq(a.id, c);
        if (cost_[f] < best) best = cost_[f], best_fact = f;
      }
      if (best_fact >= 0) facts.push_back(best_fact);
      return best;
    }
    // Both functions: the cheapest common value (or, for !=, the cheapest values).
    int best = kInf, bf1 = -1, bf2 = -1;
    for (int c : task_.valuesOf(a.id)) {
      int f1 = factEq(a.id, c);
      for (int d : task_.valuesOf(b.id)) {
        if ((c == d) != equal) continue;
        int f2 = factEq(b.id, d);
        int cost = addCost(cost_[f1], cost_[f2]);
        if (cost < best) best = cost, bf1 = f1, bf2 = f2;
      }
    }
    if (bf1 >= 0) {
      facts.push_back(bf1);
      facts.push_back(bf2);
    }
    return best;
  };
  switch (n.op) {
    case Op::kPos: facts.push_back(factPos(n.a)); return cost_[factPos(n.a)];
    case Op::kNeg: facts.push_back(factNeg(n.a)); return cost_[factNeg(n.a)];
    case Op::kWhether: {
      int best = factWhether(n.a);
      for (int f : {factPos(n.a), factNeg(n.a)}) {
        if (cost_[f] < cost_[best]) best = f;
      }
      facts.push_back(best);
      return cost_[best];
    }
    case Op::kValue: {
      int best = factValue(n.a);
      for (int v : task_.valuesOf(n.a)) {
        int f = factEq(n.a, v);
        if (cost_[f] < cost_[best]) best = f;
      }
      facts.push_back(best);
      return cost_[best];
    }
    case Op::kEq:
    case Op::kNeq: {
      GroundTerm a = n.t1, b = n.t2;
      if (!a.is_fn) std::swap(a, b);
      return eqCost(a, b, n.op == Op::kEq);
    }
    default: return 0;
  }
}

int RelaxedPlanHeuristic::condCost(const GroundCondition& c, int node, const KState& s) const {
  using Op = CondNode::Op;
  const CondNode& n = c.nodes[node];
  switch (n.op) {
    case Op::kTrue: return 0;
    case Op::kFalse: return kInf;
    case Op::kNot: return 0;  // negated queries: optimistic
    case Op::kPosDyn:
    case Op::kNegDyn:
    case Op::kWhetherDyn: return 0;
    case Op::kExtern: {
      // Static calls have one answer forever. A call on function values costs
      // the cheapest values that make it true (optimistic when too many).
      if (task_.externIsStatic(n.a)) return task_.holdsNode(c, node, s) ? 0 : kInf;
      return cheapestAssignment(*externFacts(n.a), nullptr);
    }
    case Op::kAnd: {
      int sum = 0;
      for (int i = 0; i < n.count && sum != kInf; ++i) sum = addCost(sum, condCost(c, n.first + i, s));
      return sum;
    }
    case Op::kOr: {
      int best = kInf;
      for (int i = 0; i < n.count; ++i) best = std::min(best, condCost(c, n.first + i, s));
      return best;
    }
    default: {
      thread_local std::vector<int> facts;
      return leafFacts(n, s, facts);
    }
  }
}

const RelaxedPlanHeuristic::ExternFacts* RelaxedPlanHeuristic::externFacts(int call) const {
  if (extern_facts_.empty()) extern_facts_.resize(task_.numExternCalls());
  auto& slot = extern_facts_[static_cast<std::size_t>(call)];
  if (slot) return slot.get();
  slot = std::make_unique<ExternFacts>();
  const auto* assignments = task_.externAssignments(call);
  if (!assignments) {
    slot->optimistic = true;
    return slot.get();
  }
  if (assignments->empty()) return slot.get();  // false whatever the values
  std::size_t combos = 1;
  for (const auto& [fn, value] : assignments->front()) {
    (void)value;
    combos *= task_.valuesOf(fn).size();
  }
  slot->optimistic = assignments->size() == combos;  // true whatever the values
  slot->stride = static_cast<int>(assignments->front().size());
  // Grouped by the first argument's fact, so that a group whose first fact
  // is not yet reached is skipped whole.
  std::map<int, std::vector<int>> groups;
  for (const auto& a : *assignments) {
    auto& rest = groups[factEq(a[0].first, a[0].second)];
    for (std::size_t k = 1; k < a.size(); ++k) rest.push_back(factEq(a[k].first, a[k].second));
  }
  for (auto& [first, rest] : groups) {
    slot->facts.push_back(first);
    slot->groups.push_back(std::move(rest));
  }
  for (const auto& [fn, value] : assignments->front()) {
    (void)value;
    slot->all_fns.push_back(fn);
  }
  return slot.get();
}

int RelaxedPlanHeuristic::cheapestAssignment(const ExternFacts& e, std::vector<int>* facts) const {
  if (e.optimistic) return 0;
  // The same answer while no value of its functions got cheaper (an
  // operator is re-evaluated whenever any fact of it improves).
  std::uint64_t stamp = 0;
  for (int fn : e.all_fns) stamp += fn_version_[static_cast<std::size_t>(fn)];
  if (!facts && e.cached_evaluation == evaluation_ && e.cached_stamp == stamp) return e.cached_cost;
  const int cost = cheapestAssignmentNow(e, facts);
  e.cached_evaluation = evaluation_;
  e.cached_stamp = stamp;
  e.cached_cost = cost;
  return cost;
}

int RelaxedPlanHeuristic::cheapestAssignmentNow(const ExternFacts& e, std::vector<int>* facts) const {
  int best = kInf;
  std::size_t pick_group = 0, pick = 0;
  const std::size_t rest = e.stride > 0 ? static_cast<std::size_t>(e.stride - 1) : 0;
  for (std::size_t g = 0; g < e.facts.size() && best > 0; ++g) {
    const int first = e.facts[g];
    const int c0 = first < 0 ? kInf : cost_[first];
    if (c0 >= best) continue;
    if (rest == 0) {
      best = c0, pick_group = g;
      continue;
    }
    const auto& r = e.groups[g];
    for (std::size_t i = 0; i + rest <= r.size(); i += rest) {
      int sum = c0;
      for (std::size_t k = 0; k < rest && sum < best; ++k) {
        int f = r[i + k];
        sum = addCost(sum, f < 0 ? kInf : cost_[f]);
      }
      if (sum < best) best = sum, pick_group = g, pick = i;
      if (best == 0) break;
    }
  }
  if (facts && best != kInf) {
    facts->push_back(e.facts[pick_group]);
    for (std::size_t k = 0; k < rest; ++k) facts->push_back(e.groups[pick_group][pick + k]);
  }
  return best;
}

void RelaxedPlanHeuristic::markNeeded(const GroundCondition& c, int node, const KState& s,
                                      std::vector<int>& stack) const {
  using Op = CondNode::Op;
  const CondNode& n = c.nodes[node];
  switch (n.op) {
    case Op::kAnd:
      for (int i = 0; i < n.count; ++i) markNeeded(c, n.first + i, s, stack);
      return;
    case Op::kOr: {
      int best = kInf, pick = -1;
      for (int i = 0; i < n.count; ++i) {
        int cost = condCost(c, n.first + i, s);
        if (cost < best) best = cost, pick = n.first + i;
      }
      if (pick >= 0) markNeeded(c, pick, s, stack);
      return;
    }
    case Op::kExtern: {
      if (task_.externIsStatic(n.a)) return;
      cheapestAssignment(*externFacts(n.a), &stack);
      return;
    }
    case Op::kTrue:
    case Op::kFalse:
    case Op::kNot:
    case Op::kPosDyn:
    case Op::kNegDyn:
    case Op::kWhetherDyn: return;
    default: {
      std::vector<int> facts;
      leafFacts(n, s, facts);
      for (int f : facts) stack.push_back(f);
    }
  }
}

void RelaxedPlanHeuristic::update(int i, bool again) {
  const int c = opCost(i);
  if (c == kInf || (!again && c >= op_cost_[i])) return;
  op_cost_[i] = c;
  const Op& op = ops_[i];
  const int after = op.action >= 0 ? addCost(c, 1) : c;
  for (int f : op.adds) set(f, after, i);
  for (const auto& [from, to] : op.copies) {
    if (cost_[from] != kInf) set(to, addCost(after, cost_[from]), i);
  }
  propagate();
}

// Of two equally cheap achievers of a fact: an action's over a free
// derivation's over a free operator's (an exclusive-or rule), of actions
// the one listed last, of derivations the one from the fact listed first;
// of free operators the first that came, and the initial state stays. So a
// fact is never achieved through a cycle of things that cost nothing (a
// free operator's inputs had their cost before it offered it), and where no
// free operator ties, the same one is kept whatever the order offers come
// in.
bool RelaxedPlanHeuristic::prefer(int a, int b) const {
  if (b == kInitial) return false;
  auto rank = [&](int x) {
    if (x <= kDerivedBase) return 1;
    return ops_[static_cast<std::size_t>(x)].action >= 0 ? 2 : 0;
  };
  const int ra = rank(a), rb = rank(b);
  if (ra != rb) return ra > rb;
  return ra > 0 && a > b;
}

// A fact cheaper than before: kept, queued to be settled, and its free
// derivations queued; as cheap: the achiever preferred kept.
void RelaxedPlanHeuristic::set(int fact, int cost, int achiever) {
  if (cost == cost_[fact]) {
    if (prefer(achiever, achiever_[fact])) achiever_[fact] = achiever;
    return;
  }
  if (cost > cost_[fact]) return;
  cost_[fact] = cost;
  achiever_[fact] = achiever;
  if (const int fn = eq_fn_[static_cast<std::size_t>(fact)]; fn >= 0) ++fn_version_[static_cast<std::size_t>(fn)];
  work_.push_back(fact);
  if (propagation_ == Propagation::kSweep) return;
  if (cost >= kBuckets) {
    dear_.emplace_back(cost, fact);
    std::push_heap(dear_.begin(), dear_.end(), std::greater<>());
  } else {
    if (static_cast<std::size_t>(cost) >= buckets_.size()) buckets_.resize(static_cast<std::size_t>(cost) + 1);
    buckets_[static_cast<std::size_t>(cost)].push_back(fact);
  }
}

// Free derivations: Kw(p) gives both K(p) and K(!p) (branching); Kv(f)
// gives every K(f = c); LCW gives K(!p) for covered atoms.
void RelaxedPlanHeuristic::propagate() {
  while (!work_.empty()) {
    int f = work_.back();
    work_.pop_back();
    int c = cost_[f];
    // K(p) and K(!p) imply Kw(p) too, but that is read off at query time
    // (a Kw fact derived from K(p) must not yield K(!p)).
    if (f < 2 * atoms_) {
      continue;
    } else if (f < 3 * atoms_) {
      int a = f - 2 * atoms_;
      if (!branchable_atom_[a]) continue;
      set(factPos(a), c, kDerivedBase - f);
      set(factNeg(a), c, kDerivedBase - f);
    } else if (f < 3 * atoms_ + fns_) {
      int fn = f - 3 * atoms_;
      if (!branchable_fn_[fn]) continue;
      for (int v : task_.valuesOf(fn)) set(factEq(fn, v), c, kDerivedBase - f);
    } else if (f < lcw_base_) {
      continue;  // K(f = c) implies Kv(f), read off at query time (as for Kw)
    } else {
      int p = f - lcw_base_;
      for (int a = 0; a < atoms_; ++a) {
        const auto& cov = task_.lcwCovering(a);
        if (std::find(cov.begin(), cov.end(), p) != cov.end()) set(factNeg(a), c, kDerivedBase - f);
      }
    }
  }
}

// Every operator again, until no fact gets cheaper and no achiever changes.
void RelaxedPlanHeuristic::sweep(const KState& s) {
  for (bool changed = true; changed;) {
    const std::vector<int> before = achiever_;
    const std::vector<int> costs = cost_;
    for (std::size_t k = 0; k < conjuncts_.size(); ++k) conjunct_cost_[k] = conjunctCost(conjuncts_[k], s);
    for (int i = 0; i < static_cast<int>(ops_.size()); ++i) update(i, true);
    changed = costs != cost_ || before != achiever_;
  }
}

// Fact f taken at cost c: settled, unless it was already or is cheaper
// since; then the conjuncts that read it, and the operators that copy it.
void RelaxedPlanHeuristic::settle(int f, int c, const KState& s) {
  if (settled_[f] || cost_[f] != c) return;
  settled_[f] = 1;
  for (int k : fact_conjuncts_[f]) {
    const Conjunct& j = conjuncts_[k];
    bool cheaper = false;
    if (c < conjunct_cost_[k]) {
      const int now = conjunctCost(j, s);
      cheaper = now < conjunct_cost_[k];
      if (cheaper) conjunct_cost_[k] = now;
    }
    if (j.needs && !reached_[k]) {
      reached_[k] = 1;
      for (int o : conjunct_ops_[k])
        if (--waiting_[o] == 0 && !dead_[o]) update(o, false);
    } else if (cheaper) {
      for (int o : conjunct_ops_[k])
        if (waiting_[o] == 0 && !dead_[o]) update(o, false);
    }
  }
  for (int o : fact_copy_ops_[f])
    if (!dead_[o] && waiting_[o] == 0 && op_cost_[o] != kInf) update(o, true);
}

int RelaxedPlanHeuristic::evaluate(const KState& s) {
  std::fill(cost_.begin(), cost_.end(), kInf);
  std::fill(achiever_.begin(), achiever_.end(), kInitial);
  for (auto& b : buckets_) b.clear();
  dear_.clear();
  work_.clear();
  ++evaluation_;
  std::fill(fn_version_.begin(), fn_version_.end(), 0);
  branchable_atom_.resize(atoms_);
  branchable_fn_.resize(fns_);
  for (int a = 0; a < atoms_; ++a) {
    branchable_atom_[a] = atom_forgettable_[a] || !(task_.knownTrue(s, a) || task_.knownFalse(s, a));
  }
  for (int f = 0; f < fns_; ++f) branchable_fn_[f] = fn_forgettable_[f] || task_.value(s, f) < 0;
  for (int a = 0; a < atoms_; ++a) {
    if (task_.knownTrue(s, a)) set(factPos(a), 0, kInitial);
    if (task_.knownFalse(s, a)) set(factNeg(a), 0, kInitial);
    if (!task_.knownTrue(s, a) && !task_.knownFalse(s, a) && task_.knownWhether(s, a)) set(factWhether(a), 0, kInitial);
  }
  for (int f = 0; f < fns_; ++f) {
    int v = task_.value(s, f);
    if (v >= 0 && factEq(f, v) >= 0) set(factEq(f, v), 0, kInitial);
    if (v < 0 && task_.valueKnownWhether(s, f)) set(factValue(f), 0, kInitial);
  }
  for (int p = 0; p < task_.numLcwPatterns(); ++p) {
    if (task_.lcwActive(s, p)) set(factLcw(p), 0, kInitial);
  }
  propagate();
  if (!dead_known_) {
    // What reads no fact and calls no extern has one answer in every state.
    fixed_cost_.assign(conjuncts_.size(), kInf);
    for (std::size_t k = 0; k < conjuncts_.size(); ++k)
      if (conjuncts_[k].fixed) fixed_cost_[k] = conjunctCost(conjuncts_[k], s);
    for (std::size_t i = 0; i < ops_.size(); ++i)
      for (int x = op_terms_begin_[i]; x < op_terms_begin_[i + 1]; ++x)
        if (conjuncts_[op_terms_[x]].fixed && fixed_cost_[op_terms_[x]] == kInf) dead_[i] = 1;
    dead_known_ = true;
  }
  if (propagation_ == Propagation::kSweep) {
    sweep(s);
  } else {
    // Cheapest first (Knuth's generalisation of Dijkstra's algorithm: an
    // operator costs at least each fact it reads): the fact taken from the
    // cheapest bucket is settled, nothing can make it cheaper any more. A
    // conjunct is worked out again only when a fact it reads settles cheaper
    // than the conjunct's cost (nothing else can make it cheaper), once for
    // all the operators that share it; an operator's cost is the sum of its
    // conjuncts', taken once each of its conjuncts that needs a fact has one
    // settled and again when one of them gets cheaper; copies are made again
    // when a value they copy settles. (A first-in first-out queue of
    // operators evaluated each one whole whenever a fact it reads got
    // cheaper: 3.7 times each on a 12x4 bar.)
    std::fill(settled_.begin(), settled_.end(), 0);
    std::fill(op_cost_.begin(), op_cost_.end(), kInf);
    for (std::size_t k = 0; k < conjuncts_.size(); ++k) {
      const Conjunct& j = conjuncts_[k];
      conjunct_cost_[k] = j.fixed ? fixed_cost_[k] : j.needs ? kInf : conjunctCost(j, s);
    }
    waiting_ = op_needs_;
    reached_.assign(conjuncts_.size(), 0);
    for (int i = 0; i < static_cast<int>(ops_.size()); ++i)
      if (waiting_[i] == 0 && !dead_[i]) update(i, false);
    for (std::size_t b = 0; b < buckets_.size(); ++b) {
      for (std::size_t head = 0; head < buckets_[b].size(); ++head) settle(buckets_[b][head], static_cast<int>(b), s);
    }
    // The dearer facts (costs add up, so they can grow with the depth of
    // the relaxed plan), cheapest first from a heap.
    while (!dear_.empty()) {
      std::pop_heap(dear_.begin(), dear_.end(), std::greater<>());
      const auto [c, f] = dear_.back();
      dear_.pop_back();
      settle(f, c, s);
    }
  }
  const GroundCondition& goal = task_.goal();
  if (condCost(goal, goal.root, s) == kInf) {
    used_.assign(task_.actions().size(), 0);
    return kDeadEnd;
  }
  // Extract a relaxed plan: best supporters back from the goal.
  std::fill(marked_.begin(), marked_.end(), 0);
  used_.assign(task_.actions().size(), 0);
  std::vector<char>& used = used_;
  std::vector<int> stack;
  markNeeded(goal, goal.root, s, stack);
  int count = 0;
  while (!stack.empty()) {
    int f = stack.back();
    stack.pop_back();
    if (marked_[f]) continue;
    marked_[f] = 1;
    int ach = achiever_[f];
    if (ach == kInitial) continue;
    if (ach <= kDerivedBase) {
      stack.push_back(kDerivedBase - ach);
      continue;
    }
    const Op& op = ops_[ach];
    if (op.action >= 0 && !used[op.action]) {
      used[op.action] = 1;
      ++count;
    }
    for (int pf : op.pre_facts) stack.push_back(pf);
    if (op.pre) markNeeded(*op.pre, op.pre->root, s, stack);
    if (op.cond) markNeeded(*op.cond, op.cond->root, s, stack);
    for (const auto& [from, to] : op.copies) {
      if (to == f) stack.push_back(from);
    }
  }
  return count;
}

}  // namespace kvp::knowledge
