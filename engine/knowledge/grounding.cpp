// Grounding: GroundTask's constructors and the Grounder that fills a
// GroundModel (task.h) from a Domain and Problem — fluents, the initial
// knowledge, ground actions with static facts and eager externs folded
// away, the goal, the state layout and the initial state (the static
// relevance is relevance.cpp's). Over 700 lines for one reason: its stages
// read the same tables of initial knowledge (what is static, what is
// known), which is what lets them fold static facts away.

#include <algorithm>
#include <chrono>
#include <deque>
#include <functional>
#include <set>

#include "knowledge/grounding.h"
#include "knowledge/task.h"

namespace kvp::knowledge {

namespace {

// A condition tree before flattening into the arena.
struct TNode {
  CondNode node;
  std::vector<TNode> kids;
};

TNode leaf(CondNode::Op op, int a = 0) {
  TNode t;
  t.node.op = op;
  t.node.a = a;
  return t;
}

bool isConst(const TNode& t, CondNode::Op op) { return t.node.op == op; }

// Writes `t` at nodes[index]; its children go to a contiguous range.
void place(const TNode& t, int index, GroundCondition& out) {
  out.nodes[index] = t.node;
  if (t.kids.empty()) return;
  int first = static_cast<int>(out.nodes.size());
  out.nodes.resize(out.nodes.size() + t.kids.size());
  out.nodes[index].first = first;
  out.nodes[index].count = static_cast<int>(t.kids.size());
  for (std::size_t i = 0; i < t.kids.size(); ++i) place(t.kids[i], first + static_cast<int>(i), out);
}

GroundCondition finish(const TNode& t) {
  GroundCondition c;
  c.nodes.resize(1);
  place(t, 0, c);
  c.root = 0;
  return c;
}

}  // namespace

namespace detail {

// Does the work of the GroundTask constructor: fills the model, calling
// back into the task for what grounding shares with the searches (state
// bits, inference, the extern cache).
class Grounder {
 public:
  Grounder(GroundTask& t, GroundModel& m) : t_(t), m_(m), d_(m.domain) {}

  void run() {
    findFluents();
    readInit();
    groundActions();
    groundGoal();
    layout();
    buildInitial();
    computeRelevance(m_);
  }

 private:
  GroundTask& t_;
  GroundModel& m_;
  const Domain& d_;
  std::unordered_map<std::string, int> call_index_;  // extern call (groundKey of its arguments) -> index
  std::vector<bool> fluent_pred_, fluent_fn_;
  // Initial knowledge by atom/function key, for static folding and the initial state.
  std::unordered_map<std::string, bool> init_literal_;  // atom key -> true (pos) / false (neg)
  std::set<std::string> init_whether_;
  std::unordered_map<std::string, int> init_value_;                       // fn key -> constant
  std::set<std::string> init_known_value_;                                // Kv
  std::vector<std::vector<std::pair<std::vector<int>, bool>>> init_xor_;  // atom keys (pred+args), negative
  std::vector<std::vector<int>> init_lcw_;                                // patterns
  std::vector<int> init_lcw_index_;
  std::vector<int> init_xor_index_;
  std::vector<bool> init_xor_exclusive_;  // parallel to init_xor_

  // --- fluents ---------------------------------------------------------------
  void markEffects(const std::vector<Effect>& effects) {
    for (const Effect& e : effects) {
      switch (e.kind) {
        case Effect::Kind::kAtom: fluent_pred_[e.atom.predicate] = true; break;
        case Effect::Kind::kAssign:
        case Effect::Kind::kValue: fluent_fn_[e.lhs.id] = true; break;
        case Effect::Kind::kXor:
          for (const auto& l : e.literals) fluent_pred_[l.first.predicate] = true;
          break;
        case Effect::Kind::kWhen:
        case Effect::Kind::kForall: markEffects(e.body); break;
      }
    }
  }

  void findFluents() {
    fluent_pred_.assign(d_.predicates.size(), false);
    fluent_fn_.assign(d_.functions.size(), false);
    for (const auto& a : d_.actions) markEffects(a.effects);
    // What the initial state leaves to be sensed or decided by branching is fluent too.
    for (const Effect& e : m_.problem.init) {
      if (e.kind == Effect::Kind::kAtom && e.db == Database::kKw) fluent_pred_[e.atom.predicate] = true;
      if (e.kind == Effect::Kind::kValue) fluent_fn_[e.lhs.id] = true;
      if (e.kind == Effect::Kind::kXor) {
        for (const auto& l : e.literals) fluent_pred_[l.first.predicate] = true;
      }
    }
  }

  // --- terms ----------------------------------------------------------------
  static int bound(const Term& term, const std::vector<int>& binding) {
    return term.kind == Term::Kind::kVariable ? binding[term.id] : term.id;
  }

  std::vector<int> symbolKey(int symbol, const std::vector<Term>& args, const std::vector<int>& binding) const {
    std::vector<int> k{symbol};
    for (const auto& a : args) k.push_back(bound(a, binding));
    return k;
  }

  int internAtom(const std::vector<int>& k) {
    std::string s = groundKey(k);
    auto it = m_.atom_index.find(s);
    if (it != m_.atom_index.end()) return it->second;
    int id = static_cast<int>(m_.atoms.size());
    m_.atom_index.emplace(std::move(s), id);
    m_.atoms.push_back(k);
    return id;
  }

  int internFn(const std::vector<int>& k) {
    std::string s = groundKey(k);
    auto it = m_.fn_index.find(s);
    if (it != m_.fn_index.end()) return it->second;
    int id = static_cast<int>(m_.fns.size());
    m_.fn_index.emplace(std::move(s), id);
    m_.fns.push_back(k);
    m_.fn_values.push_back(d_.constantsOf(d_.functions[k[0]].value_type));
    return id;
  }

  // A static function's value, or -1 when not known (and never will be).
  int staticValue(const std::vector<int>& fk) const {
    auto it = init_value_.find(groundKey(fk));
    return it == init_value_.end() ? -1 : it->second;
  }

  // Term → ground term; `unknown` is set for a static function without a value.
  GroundTerm groundTerm(const Term& term, const std::vector<int>& binding, bool& unknown) {
    unknown = false;
    if (term.kind != Term::Kind::kFunction) return {false, bound(term, binding)};
    std::vector<int> fk = symbolKey(term.id, term.args, binding);
    if (!fluent_fn_[term.id]) {
      int v = staticValue(fk);
      if (v >= 0) return {false, v};
      unknown = true;
      return {false, -1};
    }
    return {true, internFn(fk)};
  }

  // --- atoms -----------------------------------------------------------------
  // Static truth of a ground static atom: K(p) / K(!p).
  bool staticPos(const std::vector<int>& ak) const {
    auto it = init_literal_.find(groundKey(ak));
    return it != init_literal_.end() && it->second;
  }
  bool staticNeg(const std::vector<int>& ak) const {
    auto it = init_literal_.find(groundKey(ak));
    if (it != init_literal_.end()) return !it->second;
    for (const auto& pat : init_lcw_) {
      if (matches(pat, ak)) return true;
    }
    return false;
  }
  static bool matches(const std::vector<int>& pattern, const std::vector<int>& ak) {
    if (pattern.size() != ak.size() || pattern[0] != ak[0]) return false;
    for (std::size_t i = 1; i < ak.size(); ++i) {
      if (pattern[i] >= 0 && pattern[i] != ak[i]) return false;
    }
    return true;
  }

  // Ground atom reference: a plain atom index, or a dynamic atom whose
  // arguments include function terms (every instance pre-interned).
  struct AtomRef {
    bool dyn = false;
    int id = -1;
    bool fixed = false;  // static atom with folded truth
    bool pos = false, neg = false;
    bool unknown_arg = false;  // a static function argument without value
  };

  AtomRef groundAtom(const Atom& atom, const std::vector<int>& binding) {
    AtomRef r;
    std::vector<GroundTerm> args;
    bool any_fn = false;
    for (const auto& a : atom.args) {
      bool unknown = false;
      GroundTerm g = groundTerm(a, binding, unknown);
      if (unknown) {
        r.unknown_arg = true;
        return r;
      }
      any_fn |= g.is_fn;
      args.push_back(g);
    }
    if (!any_fn) {
      std::vector<int> ak{atom.predicate};
      for (const auto& g : args) ak.push_back(g.id);
      if (!fluent_pred_[atom.predicate]) {
        r.fixed = true;
        r.pos = staticPos(ak);
        r.neg = staticNeg(ak);
        return r;
      }
      r.id = internAtom(ak);
      return r;
    }
    // Dynamic: intern every instance the function values can produce.
    std::function<void(std::size_t, std::vector<int>&)> each = [&](std::size_t i, std::vector<int>& ak) {
      if (i == args.size()) {
        internAtom(ak);
        return;
      }
      if (!args[i].is_fn) {
        ak.push_back(args[i].id);
        each(i + 1, ak);
        ak.pop_back();
        return;
      }
      for (int v : m_.fn_values[args[i].id]) {
        ak.push_back(v);
        each(i + 1, ak);
        ak.pop_back();
      }
    };
    std::vector<int> ak{atom.predicate};
    each(0, ak);
    r.dyn = true;
    r.id = static_cast<int>(m_.dyn_atoms.size());
    m_.dyn_atoms.push_back({atom.predicate, std::move(args)});
    return r;
  }

  // --- conditions ---------------------------------------------------------------
  TNode compile(const Formula& f, std::vector<int>& binding) {
    using Op = CondNode::Op;
    switch (f.op) {
      case Formula::Op::kTrue: return leaf(Op::kTrue);
      case Formula::Op::kKnowAtom:
      case Formula::Op::kKnowWhether: {
        AtomRef r = groundAtom(f.atom, binding);
        if (r.unknown_arg) return leaf(Op::kFalse);
        bool whether = f.op == Formula::Op::kKnowWhether;
        if (r.fixed) {
          bool v = whether ? (r.pos || r.neg) : (f.negative ? r.neg : r.pos);
          return leaf(v ? Op::kTrue : Op::kFalse);
        }
        if (whether) return leaf(r.dyn ? Op::kWhetherDyn : Op::kWhether, r.id);
        if (f.negative) return leaf(r.dyn ? Op::kNegDyn : Op::kNeg, r.id);
        return leaf(r.dyn ? Op::kPosDyn : Op::kPos, r.id);
      }
      case Formula::Op::kKnowEqual: {
        bool ua = false, ub = false;
        GroundTerm a = groundTerm(f.lhs, binding, ua);
        GroundTerm b = groundTerm(f.rhs, binding, ub);
        if (ua || ub) return leaf(Op::kFalse);
        if (!a.is_fn && !b.is_fn) {
          // Distinct constants denote distinct objects (unique names).
          bool eq = a.id == b.id;
          return leaf(eq != f.negative ? Op::kTrue : Op::kFalse);
        }
        TNode n = leaf(f.negative ? Op::kNeq : Op::kEq);
        n.node.t1 = a;
        n.node.t2 = b;
        return n;
      }
      case Formula::Op::kKnowValue: {
        bool u = false;
        GroundTerm g = groundTerm(f.lhs, binding, u);
        if (u) return leaf(Op::kFalse);
        if (!g.is_fn) return leaf(Op::kTrue);
        return leaf(Op::kValue, g.id);
      }
      case Formula::Op::kExtern: {
        GroundModel::ExternCall call{f.extern_id, {}};
        bool all_constant = true;
        for (const auto& a : f.extern_args) {
          bool u = false;
          GroundTerm g = groundTerm(a, binding, u);
          if (u) return leaf(Op::kFalse);
          all_constant = all_constant && !g.is_fn;
          call.args.push_back(g);
        }
        if (all_constant && m_.options.eager_externs && m_.domain.externs[f.extern_id].cached) {
          std::vector<int> args;
          for (const auto& g : call.args) args.push_back(g.id);
          return leaf(t_.callExternOn(f.extern_id, args) ? Op::kTrue : Op::kFalse);
        }
        // One index a distinct call: many actions ask the same (an arm's
        // motion clear of each other arm), and what is learnt of a call
        // (its true assignments) is kept per index.
        std::vector<int> key{f.extern_id};
        for (const auto& g : call.args) {
          key.push_back(g.is_fn ? 1 : 0);
          key.push_back(g.id);
        }
        auto [it, fresh] = call_index_.emplace(groundKey(key), static_cast<int>(m_.calls.size()));
        if (fresh) m_.calls.push_back(std::move(call));
        return leaf(Op::kExtern, it->second);
      }
      case Formula::Op::kNot: {
        TNode k = compile(f.kids[0], binding);
        if (isConst(k, Op::kTrue)) return leaf(Op::kFalse);
        if (isConst(k, Op::kFalse)) return leaf(Op::kTrue);
        TNode n = leaf(Op::kNot);
        n.kids.push_back(std::move(k));
        return n;
      }
      case Formula::Op::kAnd:
      case Formula::Op::kOr: {
        std::vector<TNode> kids;
        for (const auto& k : f.kids) kids.push_back(compile(k, binding));
        return junction(f.op == Formula::Op::kAnd, std::move(kids));
      }
      case Formula::Op::kForall:
      case Formula::Op::kExists: {
        std::vector<TNode> kids;
        for (int c : d_.constantsOf(f.var_type)) {
          binding[f.var] = c;
          kids.push_back(compile(f.kids[0], binding));
        }
        binding[f.var] = -1;
        return junction(f.op == Formula::Op::kForall, std::move(kids));
      }
    }
    return leaf(Op::kFalse);
  }

  // And/Or with constant folding; extern calls go last (they are the expensive ones).
  static TNode junction(bool conj, std::vector<TNode> kids) {
    using Op = CondNode::Op;
    Op unit = conj ? Op::kTrue : Op::kFalse;
    Op zero = conj ? Op::kFalse : Op::kTrue;
    std::vector<TNode> keep;
    for (auto& k : kids) {
      if (isConst(k, zero)) return leaf(zero);
      if (isConst(k, unit)) continue;
      if (k.node.op == (conj ? Op::kAnd : Op::kOr)) {  // flatten nested junctions
        for (auto& kk : k.kids) keep.push_back(std::move(kk));
      } else {
        keep.push_back(std::move(k));
      }
    }
    if (keep.empty()) return leaf(unit);
    if (keep.size() == 1) return std::move(keep[0]);
    std::stable_partition(keep.begin(), keep.end(), [](const TNode& n) { return n.node.op != Op::kExtern; });
    TNode n = leaf(conj ? Op::kAnd : Op::kOr);
    n.kids = std::move(keep);
    return n;
  }

  // --- effects ---------------------------------------------------------------
  int internPattern(const std::vector<int>& pat) {
    for (std::size_t i = 0; i < m_.lcw_patterns.size(); ++i) {
      if (m_.lcw_patterns[i] == pat) return static_cast<int>(i);
    }
    m_.lcw_patterns.push_back(pat);
    return static_cast<int>(m_.lcw_patterns.size()) - 1;
  }

  int internClause(std::vector<Lit> lits, bool exclusive = true) {
    std::sort(lits.begin(), lits.end());
    lits.erase(std::unique(lits.begin(), lits.end()), lits.end());
    for (std::size_t i = 0; i < m_.clauses.size(); ++i) {
      if (m_.clauses[i].lits == lits && m_.clauses[i].exclusive == exclusive) return static_cast<int>(i);
    }
    m_.clauses.push_back({std::move(lits), exclusive});
    return static_cast<int>(m_.clauses.size()) - 1;
  }

  void compileEffects(const std::vector<Effect>& effects, std::vector<int>& binding, std::vector<GroundEffect>& out,
                      bool* sensing) {
    using K = GroundEffect::Kind;
    for (const Effect& e : effects) {
      GroundEffect g;
      switch (e.kind) {
        case Effect::Kind::kAtom: {
          if (e.db == Database::kLcw) {
            std::vector<int> pat{e.atom.predicate};
            for (const auto& a : e.atom.args) {
              if (a.kind == Term::Kind::kFunction)
                throw UnsupportedError("function terms in LCW patterns are not supported", a.where);
              pat.push_back(a.kind == Term::Kind::kVariable && a.id < 0 ? -1 : bound(a, binding));
            }
            g.kind = e.add ? K::kAddLcw : K::kDelLcw;
            g.a = internPattern(pat);
            out.push_back(std::move(g));
            break;
          }
          AtomRef r = groundAtom(e.atom, binding);
          if (r.unknown_arg) break;  // refers to an object that is never known: no effect
          KVP_ASSERT(!r.fixed, "effect on a static predicate");
          g.dyn = r.dyn;
          g.a = r.id;
          if (e.db == Database::kKw) {
            if (r.dyn) throw UnsupportedError("Kw effects on atoms with function arguments are not supported", e.where);
            g.kind = e.add ? K::kAddWhether : K::kDelWhether;
            if (e.add && sensing) *sensing = true;
          } else if (e.negative) {
            g.kind = e.add ? K::kAddNeg : K::kDelNeg;
          } else {
            g.kind = e.add ? K::kAddPos : K::kDelPos;
          }
          out.push_back(std::move(g));
          break;
        }
        case Effect::Kind::kAssign: {
          bool u = false;
          GroundTerm lhs = groundTerm(e.lhs, binding, u);
          if (u || !lhs.is_fn) break;
          GroundTerm rhs = groundTerm(e.rhs, binding, u);
          if (u) {
            if (!e.add) break;
            // Assigning a value that is never known: the function becomes unknown.
            g.kind = K::kUnassign;
            g.a = lhs.id;
            g.value = {false, -1};
            out.push_back(std::move(g));
            break;
          }
          g.kind = e.add ? K::kAssign : K::kUnassign;
          g.a = lhs.id;
          g.value = rhs;
          out.push_back(std::move(g));
          break;
        }
        case Effect::Kind::kValue: {
          bool u = false;
          GroundTerm f = groundTerm(e.lhs, binding, u);
          if (u || !f.is_fn) break;
          g.kind = e.add ? K::kAddValue : K::kDelValue;
          g.a = f.id;
          if (e.add && sensing) *sensing = true;
          out.push_back(std::move(g));
          break;
        }
        case Effect::Kind::kXor: {
          std::vector<Lit> lits;
          for (const auto& [atom, neg] : e.literals) {
            AtomRef r = groundAtom(atom, binding);
            if (r.dyn || r.fixed || r.unknown_arg) {
              throw UnsupportedError("Kx literals must be ground atoms of fluent predicates", atom.where);
            }
            lits.push_back(makeLit(r.id, neg));
          }
          g.kind = K::kAddXor;
          g.a = internClause(std::move(lits), e.exclusive);
          out.push_back(std::move(g));
          break;
        }
        case Effect::Kind::kWhen: {
          TNode c = compile(e.condition, binding);
          if (isConst(c, CondNode::Op::kFalse)) break;
          if (isConst(c, CondNode::Op::kTrue)) {
            compileEffects(e.body, binding, out, sensing);
            break;
          }
          g.kind = K::kWhen;
          g.condition = finish(c);
          compileEffects(e.body, binding, g.body, sensing);
          out.push_back(std::move(g));
          break;
        }
        case Effect::Kind::kForall: {
          for (int c : d_.constantsOf(e.var_type)) {
            binding[e.var] = c;
            compileEffects(e.body, binding, out, sensing);
          }
          binding[e.var] = -1;
          break;
        }
      }
    }
  }

  // --- the initial state -------------------------------------------------------
  void readInit() {
    std::vector<int> binding(std::max(1, m_.problem.init_slots), -1);
    auto groundArgs = [&](const Atom& atom) {
      std::vector<int> ak{atom.predicate};
      for (const auto& a : atom.args) {
        if (a.kind == Term::Kind::kFunction) {
          throw UnsupportedError(
              "initial knowledge must name constants, found a function term in " + atomToString(d_, atom), a.where);
        }
        ak.push_back(a.kind == Term::Kind::kVariable ? -1 : a.id);
      }
      return ak;
    };
    for (const Effect& e : m_.problem.init) {
      if (!e.add) throw ValidationError("initial knowledge lists what is known: del(...) is not allowed", e.where);
      switch (e.kind) {
        case Effect::Kind::kAtom: {
          std::vector<int> ak = groundArgs(e.atom);
          if (e.db == Database::kLcw) {
            init_lcw_.push_back(ak);
            break;
          }
          if (std::find(ak.begin() + 1, ak.end(), -1) != ak.end()) {
            throw TypeError("variables are allowed only in LCW patterns", e.where);
          }
          if (e.db == Database::kKw) {
            init_whether_.insert(groundKey(ak));
          } else {
            auto [it, fresh] = init_literal_.emplace(groundKey(ak), !e.negative);
            if (!fresh && it->second == e.negative) {
              throw ValidationError("initial knowledge says both " + atomToString(d_, e.atom) + " and its negation",
                                    e.where);
            }
          }
          break;
        }
        case Effect::Kind::kAssign: {
          std::vector<int> fk = symbolKey(e.lhs.id, e.lhs.args, binding);
          if (std::find(fk.begin() + 1, fk.end(), -1) != fk.end()) {
            throw TypeError("variables are allowed only in LCW patterns", e.where);
          }
          if (e.rhs.kind != Term::Kind::kConstant) {
            throw TypeError("initial function values must be constants", e.rhs.where);
          }
          auto [it, fresh] = init_value_.emplace(groundKey(fk), e.rhs.id);
          if (!fresh && it->second != e.rhs.id) {
            throw ValidationError("initial knowledge gives " + termToString(d_, e.lhs) + " two values", e.where);
          }
          break;
        }
        case Effect::Kind::kValue: {
          std::vector<int> fk = symbolKey(e.lhs.id, e.lhs.args, binding);
          if (std::find(fk.begin() + 1, fk.end(), -1) != fk.end()) {
            throw TypeError("variables are allowed only in LCW patterns", e.where);
          }
          init_known_value_.insert(groundKey(fk));
          break;
        }
        case Effect::Kind::kXor: {
          std::vector<std::pair<std::vector<int>, bool>> lits;
          for (const auto& [atom, neg] : e.literals) {
            lits.emplace_back(groundArgs(atom), neg);
            if (std::find(lits.back().first.begin() + 1, lits.back().first.end(), -1) != lits.back().first.end()) {
              throw TypeError("variables are allowed only in LCW patterns", atom.where);
            }
          }
          init_xor_.push_back(std::move(lits));
          init_xor_exclusive_.push_back(e.exclusive);
          break;
        }
        default:
          throw UnsupportedError("conditional or quantified effects are not allowed in initial knowledge", e.where);
      }
    }
  }

  void buildInitial() {
    KState& s = m_.initial;
    s.bits.assign(m_.region_offset[4] + m_.words_lcw, 0);
    s.values.assign(m_.fns.size(), -1);
    for (int a = 0; a < t_.numAtoms(); ++a) {
      auto it = init_literal_.find(groundKey(m_.atoms[a]));
      if (it != init_literal_.end()) t_.setBit(s, it->second ? GroundTask::kPos : GroundTask::kNegBits, a, true);
      if (init_whether_.count(groundKey(m_.atoms[a]))) t_.setBit(s, GroundTask::kWhetherBits, a, true);
    }
    for (int f = 0; f < t_.numFunctions(); ++f) {
      auto it = init_value_.find(groundKey(m_.fns[f]));
      if (it != init_value_.end()) s.values[f] = it->second;
      if (init_known_value_.count(groundKey(m_.fns[f]))) t_.setBit(s, GroundTask::kValueBits, f, true);
    }
    for (int p : init_lcw_index_) t_.setBit(s, GroundTask::kLcwBits, p, true);
    for (int c : init_xor_index_) s.xors.push_back(c);
    std::sort(s.xors.begin(), s.xors.end());
    s.xors.erase(std::unique(s.xors.begin(), s.xors.end()), s.xors.end());
    m_.initial_consistent = t_.infer(s);
    t_.rehash(s);
  }

  // --- actions and goal --------------------------------------------------------
  static int maxSlot(const Formula& f, int params) {
    int m = -1;
    auto term = [&](const Term& t) {
      if (t.kind == Term::Kind::kVariable && t.id < params) m = std::max(m, t.id);
      for (const auto& a : t.args) {
        if (a.kind == Term::Kind::kVariable && a.id < params) m = std::max(m, a.id);
      }
    };
    for (const auto& a : f.atom.args) term(a);
    term(f.lhs);
    term(f.rhs);
    for (const auto& a : f.extern_args) term(a);
    for (const auto& k : f.kids) m = std::max(m, maxSlot(k, params));
    return m;
  }

  void groundActions() {
    for (int s = 0; s < static_cast<int>(d_.actions.size()); ++s) {
      const ActionDecl& a = d_.actions[s];
      int params = static_cast<int>(a.params.size());
      std::vector<const Formula*> conjuncts;
      if (a.precondition.op == Formula::Op::kAnd) {
        for (const auto& k : a.precondition.kids) conjuncts.push_back(&k);
      } else {
        conjuncts.push_back(&a.precondition);
      }
      // Conjuncts checked as soon as their last parameter is bound.
      std::vector<std::vector<const Formula*>> at_slot(std::max(1, params));
      for (const Formula* c : conjuncts) {
        int m = maxSlot(*c, params);
        if (m >= 0) at_slot[m].push_back(c);
      }
      std::vector<int> binding(std::max(1, a.slots), -1);
      std::vector<std::vector<int>> domains;
      for (const auto& p : a.params) domains.push_back(d_.constantsOf(p.type));
      std::function<void(int)> rec = [&](int i) {
        if (i == params) {
          GroundAction ga;
          ga.schema = s;
          ga.args.assign(binding.begin(), binding.begin() + params);
          ga.pre = finish(compile(a.precondition, binding));
          if (ga.pre.isFalse()) return;
          setQuickReject(ga);
          compileEffects(a.effects, binding, ga.effects, &ga.sensing);
          m_.action_index.emplace(a.name + groundKey(ga.args), static_cast<int>(m_.actions.size()));
          m_.actions.push_back(std::move(ga));
          return;
        }
        for (int c : domains[i]) {
          binding[i] = c;
          bool ok = true;
          for (const Formula* f : at_slot[i]) {
            if (isConst(compile(*f, binding), CondNode::Op::kFalse)) {
              ok = false;
              break;
            }
          }
          if (ok) rec(i + 1);
        }
        binding[i] = -1;
      };
      rec(0);
    }
  }

  // The first top-level K(fn = constant) conjunct, else the first K(atom).
  static void setQuickReject(GroundAction& ga) {
    using Op = CondNode::Op;
    const CondNode& root = ga.pre.nodes[ga.pre.root];
    std::vector<const CondNode*> conj;
    if (root.op == Op::kAnd) {
      for (int i = 0; i < root.count; ++i) conj.push_back(&ga.pre.nodes[root.first + i]);
    } else {
      conj.push_back(&root);
    }
    for (const CondNode* n : conj) {
      if (n->op == Op::kEq && n->t1.is_fn != n->t2.is_fn) {
        const GroundTerm& fn = n->t1.is_fn ? n->t1 : n->t2;
        const GroundTerm& value = n->t1.is_fn ? n->t2 : n->t1;
        ga.quick_fn = fn.id;
        ga.quick_value = value.id;
        return;
      }
    }
    for (const CondNode* n : conj) {
      if (n->op == Op::kPos) {
        ga.quick_atom = n->a;
        return;
      }
    }
  }

  void groundGoal() {
    const Formula* g = m_.problem.goal ? &*m_.problem.goal : &*d_.goal;
    int slots = m_.problem.goal ? m_.problem.goal_slots : d_.goal_slots;
    std::vector<int> binding(std::max(1, slots), -1);
    m_.goal = finish(compile(*g, binding));
    // Initial Kx clauses and LCW patterns (after actions, so atoms are interned).
    for (std::size_t k = 0; k < init_xor_.size(); ++k) {
      std::vector<Lit> ls;
      for (const auto& [ak, neg] : init_xor_[k]) {
        if (!fluent_pred_[ak[0]]) continue;
        ls.push_back(makeLit(internAtom(ak), neg));
      }
      if (ls.size() >= 1) init_xor_index_.push_back(internClause(std::move(ls), init_xor_exclusive_[k]));
    }
    for (const auto& pat : init_lcw_) {
      if (fluent_pred_[pat[0]]) init_lcw_index_.push_back(internPattern(pat));
    }
  }

  void layout() {
    std::size_t wa = (m_.atoms.size() + 63) / 64;
    std::size_t wf = (m_.fns.size() + 63) / 64;
    std::size_t wl = (m_.lcw_patterns.size() + 63) / 64;
    m_.words_per_region_atoms = wa;
    m_.words_fn = wf;
    m_.words_lcw = wl;
    m_.region_offset[GroundTask::kPos] = 0;
    m_.region_offset[GroundTask::kNegBits] = wa;
    m_.region_offset[GroundTask::kWhetherBits] = 2 * wa;
    m_.region_offset[GroundTask::kValueBits] = 3 * wa;
    m_.region_offset[GroundTask::kLcwBits] = 3 * wa + wf;
    m_.atom_lcw.assign(m_.atoms.size(), {});
    for (int a = 0; a < t_.numAtoms(); ++a) {
      for (int p = 0; p < static_cast<int>(m_.lcw_patterns.size()); ++p) {
        if (matches(m_.lcw_patterns[p], m_.atoms[a])) m_.atom_lcw[a].push_back(p);
      }
    }
    m_.lcw_atoms.assign(m_.lcw_patterns.size(), {});
    for (int a = 0; a < t_.numAtoms(); ++a) {
      for (int p : m_.atom_lcw[a]) m_.lcw_atoms[p].push_back(a);
    }
    m_.lcw_cover.assign(m_.lcw_patterns.size(), std::vector<std::uint64_t>(wa, 0));
    for (std::size_t p = 0; p < m_.lcw_atoms.size(); ++p) {
      for (int a : m_.lcw_atoms[p]) m_.lcw_cover[p][static_cast<std::size_t>(a) >> 6] |= std::uint64_t{1} << (a & 63);
    }
    m_.predicate_atoms.assign(m_.domain.predicates.size(), {});
    for (int a = 0; a < t_.numAtoms(); ++a) m_.predicate_atoms[m_.atoms[a][0]].push_back(a);
    m_.atom_clauses.assign(m_.atoms.size(), {});
    for (int c = 0; c < static_cast<int>(m_.clauses.size()); ++c) {
      for (Lit l : m_.clauses[c].lits) m_.atom_clauses[litAtom(l)].push_back(c);
    }
    m_.finite_fn.assign(m_.fns.size(), false);
    for (int f = 0; f < t_.numFunctions(); ++f) m_.finite_fn[f] = !m_.fn_values[f].empty();
  }
};

}  // namespace detail

GroundTask::GroundTask(const Domain& domain, const Problem& problem, ExternRegistry* externs, TimingRegistry* timing,
                       GroundingOptions options)
    : externs_(externs), timing_(timing) {
  auto model = std::make_shared<GroundModel>(domain, problem, options);
  model_ = model;
  m_ = model.get();
  for (const auto& e : domain.externs) {
    if (!externs_ || !externs_->provides(e.name, e.arg_types.size())) {
      throw TypeError("unknown extern '" + e.name + "/" + std::to_string(e.arg_types.size()) +
                          "': no procedure of that name and arity is available",
                      e.where);
    }
  }
  startQuery();
  auto start = std::chrono::steady_clock::now();
  detail::Grounder(*this, *model).run();
  splitGoal(*model);
  detail::computePartRelevance(*model);
  if (timing_) timing_->add("planning/grounding", std::chrono::steady_clock::now() - start);
}

GroundTask::GroundTask(std::shared_ptr<const GroundModel> model, ExternRegistry* externs, TimingRegistry* timing)
    : model_(std::move(model)), m_(model_.get()), externs_(externs), timing_(timing) {
  KVP_ASSERT(m_, "a GroundTask needs a model");
  for (const auto& e : m_->domain.externs) {
    if (!externs_ || !externs_->provides(e.name, e.arg_types.size())) {
      throw TypeError("unknown extern '" + e.name + "/" + std::to_string(e.arg_types.size()) +
                          "': no procedure of that name and arity is available",
                      e.where);
    }
  }
  startQuery();
}

void GroundTask::startQuery() {
  const auto& externs = m_->domain.externs;
  extern_counts_.assign(externs.size(), {0, 0});
  extern_slots_.assign(externs.size(), nullptr);
  if (timing_) {
    for (std::size_t e = 0; e < externs.size(); ++e) {
      extern_slots_[e] = &timing_->slot("planning/externs/" + externs[e].name);
    }
  }
}

}  // namespace kvp::knowledge
