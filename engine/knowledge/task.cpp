#include "knowledge/task.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <functional>
#include <set>

namespace kvp::knowledge {

namespace {

std::string key(const std::vector<int>& v) {
  std::string k;
  k.reserve(v.size() * 4);
  for (int x : v) {
    k.append(reinterpret_cast<const char*>(&x), sizeof x);
  }
  return k;
}

inline std::uint64_t mix(std::uint64_t h, std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL + h;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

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

// Does the work of the GroundTask constructor; kept apart so that the
// header shows only what the searches use.
class Grounder {
 public:
  explicit Grounder(GroundTask& t) : t_(t), d_(t.domain_) {}

  void run() {
    t_.extern_counts_.assign(d_.externs.size(), {0, 0});
    t_.extern_slots_.assign(d_.externs.size(), nullptr);
    if (t_.timing_) {
      for (std::size_t e = 0; e < d_.externs.size(); ++e) {
        t_.extern_slots_[e] = &t_.timing_->slot("planning/externs/" + d_.externs[e].name);
      }
    }
    findFluents();
    readInit();
    groundActions();
    groundGoal();
    layout();
    buildInitial();
    computeRelevance();
  }

 private:
  GroundTask& t_;
  const Domain& d_;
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
    for (const Effect& e : t_.problem_.init) {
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
    std::string s = key(k);
    auto it = t_.atom_index_.find(s);
    if (it != t_.atom_index_.end()) return it->second;
    int id = static_cast<int>(t_.atoms_.size());
    t_.atom_index_.emplace(std::move(s), id);
    t_.atoms_.push_back(k);
    return id;
  }

  int internFn(const std::vector<int>& k) {
    std::string s = key(k);
    auto it = t_.fn_index_.find(s);
    if (it != t_.fn_index_.end()) return it->second;
    int id = static_cast<int>(t_.fns_.size());
    t_.fn_index_.emplace(std::move(s), id);
    t_.fns_.push_back(k);
    t_.fn_values_.push_back(d_.constantsOf(d_.functions[k[0]].value_type));
    return id;
  }

  // A static function's value, or -1 when not known (and never will be).
  int staticValue(const std::vector<int>& fk) const {
    auto it = init_value_.find(key(fk));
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
    auto it = init_literal_.find(key(ak));
    return it != init_literal_.end() && it->second;
  }
  bool staticNeg(const std::vector<int>& ak) const {
    auto it = init_literal_.find(key(ak));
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
      for (int v : t_.fn_values_[args[i].id]) {
        ak.push_back(v);
        each(i + 1, ak);
        ak.pop_back();
      }
    };
    std::vector<int> ak{atom.predicate};
    each(0, ak);
    r.dyn = true;
    r.id = static_cast<int>(t_.dyn_atoms_.size());
    t_.dyn_atoms_.push_back({atom.predicate, std::move(args)});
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
        GroundTask::ExternCall call{f.extern_id, {}};
        bool all_constant = true;
        for (const auto& a : f.extern_args) {
          bool u = false;
          GroundTerm g = groundTerm(a, binding, u);
          if (u) return leaf(Op::kFalse);
          all_constant = all_constant && !g.is_fn;
          call.args.push_back(g);
        }
        if (all_constant && t_.options_.eager_externs && t_.domain_.externs[f.extern_id].cached) {
          std::vector<int> args;
          for (const auto& g : call.args) args.push_back(g.id);
          return leaf(t_.callExternOn(f.extern_id, args) ? Op::kTrue : Op::kFalse);
        }
        int id = static_cast<int>(t_.calls_.size());
        t_.calls_.push_back(std::move(call));
        return leaf(Op::kExtern, id);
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
    for (std::size_t i = 0; i < t_.lcw_patterns_.size(); ++i) {
      if (t_.lcw_patterns_[i] == pat) return static_cast<int>(i);
    }
    t_.lcw_patterns_.push_back(pat);
    return static_cast<int>(t_.lcw_patterns_.size()) - 1;
  }

  int internClause(std::vector<Lit> lits, bool exclusive = true) {
    std::sort(lits.begin(), lits.end());
    lits.erase(std::unique(lits.begin(), lits.end()), lits.end());
    for (std::size_t i = 0; i < t_.clauses_.size(); ++i) {
      if (t_.clauses_[i].lits == lits && t_.clauses_[i].exclusive == exclusive) return static_cast<int>(i);
    }
    t_.clauses_.push_back({std::move(lits), exclusive});
    return static_cast<int>(t_.clauses_.size()) - 1;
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
    std::vector<int> binding(std::max(1, t_.problem_.init_slots), -1);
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
    for (const Effect& e : t_.problem_.init) {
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
            init_whether_.insert(key(ak));
          } else {
            auto [it, fresh] = init_literal_.emplace(key(ak), !e.negative);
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
          auto [it, fresh] = init_value_.emplace(key(fk), e.rhs.id);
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
          init_known_value_.insert(key(fk));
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
    KState& s = t_.initial_;
    s.bits.assign(t_.region_offset_[4] + t_.words_lcw_, 0);
    s.values.assign(t_.fns_.size(), -1);
    for (int a = 0; a < t_.numAtoms(); ++a) {
      auto it = init_literal_.find(key(t_.atoms_[a]));
      if (it != init_literal_.end()) t_.setBit(s, it->second ? GroundTask::kPos : GroundTask::kNegBits, a, true);
      if (init_whether_.count(key(t_.atoms_[a]))) t_.setBit(s, GroundTask::kWhetherBits, a, true);
    }
    for (int f = 0; f < t_.numFunctions(); ++f) {
      auto it = init_value_.find(key(t_.fns_[f]));
      if (it != init_value_.end()) s.values[f] = it->second;
      if (init_known_value_.count(key(t_.fns_[f]))) t_.setBit(s, GroundTask::kValueBits, f, true);
    }
    for (int p : init_lcw_index_) t_.setBit(s, GroundTask::kLcwBits, p, true);
    for (int c : init_xor_index_) s.xors.push_back(c);
    std::sort(s.xors.begin(), s.xors.end());
    s.xors.erase(std::unique(s.xors.begin(), s.xors.end()), s.xors.end());
    t_.initial_consistent_ = t_.infer(s);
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
          t_.action_index_.emplace(a.name + key(ga.args), static_cast<int>(t_.actions_.size()));
          t_.actions_.push_back(std::move(ga));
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
    const Formula* g = t_.problem_.goal ? &*t_.problem_.goal : &*d_.goal;
    int slots = t_.problem_.goal ? t_.problem_.goal_slots : d_.goal_slots;
    std::vector<int> binding(std::max(1, slots), -1);
    t_.goal_ = finish(compile(*g, binding));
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
    std::size_t wa = (t_.atoms_.size() + 63) / 64;
    std::size_t wf = (t_.fns_.size() + 63) / 64;
    std::size_t wl = (t_.lcw_patterns_.size() + 63) / 64;
    t_.words_per_region_atoms_ = wa;
    t_.words_fn_ = wf;
    t_.words_lcw_ = wl;
    t_.region_offset_[GroundTask::kPos] = 0;
    t_.region_offset_[GroundTask::kNegBits] = wa;
    t_.region_offset_[GroundTask::kWhetherBits] = 2 * wa;
    t_.region_offset_[GroundTask::kValueBits] = 3 * wa;
    t_.region_offset_[GroundTask::kLcwBits] = 3 * wa + wf;
    t_.atom_lcw_.assign(t_.atoms_.size(), {});
    for (int a = 0; a < t_.numAtoms(); ++a) {
      for (int p = 0; p < static_cast<int>(t_.lcw_patterns_.size()); ++p) {
        if (matches(t_.lcw_patterns_[p], t_.atoms_[a])) t_.atom_lcw_[a].push_back(p);
      }
    }
    t_.lcw_atoms_.assign(t_.lcw_patterns_.size(), {});
    for (int a = 0; a < t_.numAtoms(); ++a) {
      for (int p : t_.atom_lcw_[a]) t_.lcw_atoms_[p].push_back(a);
    }
    t_.lcw_cover_.assign(t_.lcw_patterns_.size(), std::vector<std::uint64_t>(wa, 0));
    for (std::size_t p = 0; p < t_.lcw_atoms_.size(); ++p) {
      for (int a : t_.lcw_atoms_[p]) t_.lcw_cover_[p][static_cast<std::size_t>(a) >> 6] |= std::uint64_t{1} << (a & 63);
    }
    t_.predicate_atoms_.assign(t_.domain_.predicates.size(), {});
    for (int a = 0; a < t_.numAtoms(); ++a) t_.predicate_atoms_[t_.atoms_[a][0]].push_back(a);
    t_.atom_clauses_.assign(t_.atoms_.size(), {});
    for (int c = 0; c < static_cast<int>(t_.clauses_.size()); ++c) {
      for (Lit l : t_.clauses_[c].lits) t_.atom_clauses_[litAtom(l)].push_back(c);
    }
    t_.finite_fn_.assign(t_.fns_.size(), false);
    for (int f = 0; f < t_.numFunctions(); ++f) t_.finite_fn_[f] = !t_.fn_values_[f].empty();
  }

  // --- relevance ------------------------------------------------------------------
  // Facts for relevance: every atom, and every value a ground function may
  // take (so that "the bottle is at the dishwasher" and "the bottle is at the
  // hand-off" are told apart). Polarity is ignored, which keeps the analysis
  // an over-approximation: an action it calls irrelevant can never matter.
  int valueFact(int fn, int c) const {
    const auto& vs = t_.fn_values_[fn];
    auto it = std::find(vs.begin(), vs.end(), c);
    return it == vs.end() ? -1 : value_base_[fn] + static_cast<int>(it - vs.begin());
  }
  // Every value fact of `fn`, and its "value known" fact (the last of its
  // range), which exists even for a value type without constants.
  void allValues(int fn, std::vector<int>& out) const {
    for (std::size_t i = 0; i <= t_.fn_values_[fn].size(); ++i) out.push_back(value_base_[fn] + static_cast<int>(i));
  }
  void termFacts(const GroundTerm& a, const GroundTerm& b, std::vector<int>& out) const {
    if (a.is_fn && !b.is_fn) {
      int f = valueFact(a.id, b.id);
      if (f >= 0) out.push_back(f);
    } else if (a.is_fn) {
      allValues(a.id, out);
    }
    if (b.is_fn && !a.is_fn) {
      int f = valueFact(b.id, a.id);
      if (f >= 0) out.push_back(f);
    } else if (b.is_fn) {
      allValues(b.id, out);
    }
  }
  void touched(const GroundCondition& c, std::vector<int>& facts) const {
    using Op = CondNode::Op;
    for (const CondNode& n : c.nodes) {
      switch (n.op) {
        case Op::kPos:
        case Op::kNeg:
        case Op::kWhether: facts.push_back(n.a); break;
        case Op::kPosDyn:
        case Op::kNegDyn:
        case Op::kWhetherDyn: dynAtoms(n.a, facts); break;
        case Op::kValue: allValues(n.a, facts); break;
        case Op::kEq:
        case Op::kNeq: termFacts(n.t1, n.t2, facts); break;
        case Op::kExtern:
          for (const auto& g : t_.calls_[n.a].args) {
            if (g.is_fn) allValues(g.id, facts);
          }
          break;
        default: break;
      }
    }
  }
  void dynAtoms(int dyn, std::vector<int>& facts) const {
    const auto& da = t_.dyn_atoms_[dyn];
    for (const auto& g : da.args) {
      if (g.is_fn) allValues(g.id, facts);
    }
    for (int a = 0; a < t_.numAtoms(); ++a) {
      if (t_.atoms_[a][0] == da.predicate) facts.push_back(a);  // coarse: any instance
    }
  }
  void effectTargets(const std::vector<GroundEffect>& effects, std::vector<int>& adds, std::vector<int>& needs) const {
    using K = GroundEffect::Kind;
    for (const auto& e : effects) {
      switch (e.kind) {
        case K::kAddPos:
        case K::kAddNeg:
        case K::kDelPos:
        case K::kDelNeg:
          if (e.dyn) {
            dynAtoms(e.a, adds);
          } else {
            adds.push_back(e.a);
          }
          break;
        case K::kAddWhether:
        case K::kDelWhether: adds.push_back(e.a); break;
        case K::kAssign:
        case K::kUnassign:
          if (e.value.is_fn) {
            allValues(e.a, adds);
            allValues(e.value.id, needs);
          } else if (e.value.id >= 0) {
            int f = valueFact(e.a, e.value.id);
            if (f >= 0) adds.push_back(f);
          } else {
            allValues(e.a, adds);
          }
          break;
        case K::kAddValue:
        case K::kDelValue: allValues(e.a, adds); break;
        case K::kAddXor:
          for (Lit l : t_.clauses_[e.a].lits) adds.push_back(litAtom(l));
          break;
        case K::kAddLcw:
        case K::kDelLcw:
          for (int a = 0; a < t_.numAtoms(); ++a) {
            for (int p : t_.atom_lcw_[a]) {
              if (p == e.a) adds.push_back(a);
            }
          }
          break;
        case K::kWhen:
          touched(e.condition, needs);
          effectTargets(e.body, adds, needs);
          break;
      }
    }
  }

  std::vector<int> value_base_;

  void computeRelevance() {
    const int inf = GroundTask::kIrrelevant;
    int facts = t_.numAtoms();
    value_base_.resize(t_.fns_.size());
    for (int f = 0; f < t_.numFunctions(); ++f) {
      value_base_[f] = facts;
      facts += static_cast<int>(t_.fn_values_[f].size()) + 1;
    }
    std::vector<int> dist(facts, inf);
    t_.relevance_.assign(t_.actions_.size(), inf);
    struct Info {
      std::vector<int> adds, needs;
    };
    std::vector<Info> info(t_.actions_.size());
    for (std::size_t i = 0; i < t_.actions_.size(); ++i) {
      const auto& a = t_.actions_[i];
      touched(a.pre, info[i].needs);
      effectTargets(a.effects, info[i].adds, info[i].needs);
    }
    std::vector<int> goal_facts;
    touched(t_.goal_, goal_facts);
    for (int f : goal_facts) dist[f] = 0;
    // Atoms of one exclusive-or clause are linked by inference: equally relevant.
    auto linkClauses = [&](int d) {
      for (int a = 0; a < t_.numAtoms(); ++a) {
        if (dist[a] != d) continue;
        for (int c : t_.atom_clauses_[a]) {
          for (Lit l : t_.clauses_[c].lits) dist[litAtom(l)] = std::min(dist[litAtom(l)], d);
        }
      }
    };
    linkClauses(0);
    // An action at distance d touches a fact at distance d; its needs are at d + 1.
    for (int d = 0; d <= static_cast<int>(t_.actions_.size()); ++d) {
      bool any = false;
      for (std::size_t i = 0; i < t_.actions_.size(); ++i) {
        if (t_.relevance_[i] != inf) continue;
        bool hit = false;
        for (int f : info[i].adds) hit = hit || dist[f] <= d;
        if (!hit) continue;
        t_.relevance_[i] = d;
        any = true;
        for (int f : info[i].needs) dist[f] = std::min(dist[f], d + 1);
      }
      linkClauses(d + 1);
      if (!any) {
        bool later = false;
        for (int x : dist) later = later || (x > d && x < inf);
        if (!later) break;
      }
    }
    t_.atom_relevance_.assign(dist.begin(), dist.begin() + t_.numAtoms());
    t_.fn_relevance_.assign(t_.fns_.size(), inf);
    for (int f = 0; f < t_.numFunctions(); ++f) {
      for (std::size_t i = 0; i <= t_.fn_values_[f].size(); ++i) {
        t_.fn_relevance_[f] = std::min(t_.fn_relevance_[f], dist[value_base_[f] + static_cast<int>(i)]);
      }
    }
  }
};

// ---------------------------------------------------------------------------

GroundTask::GroundTask(const Domain& domain, const Problem& problem, ExternRegistry* externs, TimingRegistry* timing,
                       GroundingOptions options)
    : domain_(domain), problem_(problem), externs_(externs), timing_(timing), options_(options) {
  for (const auto& e : domain_.externs) {
    if (!externs_ || !externs_->provides(e.name, e.arg_types.size())) {
      throw TypeError("unknown extern '" + e.name + "/" + std::to_string(e.arg_types.size()) +
                          "': no procedure of that name and arity is available",
                      e.where);
    }
  }
  auto start = std::chrono::steady_clock::now();
  Grounder(*this).run();
  splitGoal();
  if (timing_) timing_->add("planning/grounding", std::chrono::steady_clock::now() - start);
}

GroundTask::~GroundTask() = default;

std::string GroundTask::atomName(int atom) const {
  const auto& k = atoms_[atom];
  std::string s = domain_.predicates[k[0]].name + "(";
  for (std::size_t i = 1; i < k.size(); ++i) s += (i > 1 ? ", " : "") + domain_.constants[k[i]].name;
  return s + ")";
}

std::string GroundTask::functionName(int fn) const {
  const auto& k = fns_[fn];
  std::string s = domain_.functions[k[0]].name + "(";
  for (std::size_t i = 1; i < k.size(); ++i) s += (i > 1 ? ", " : "") + domain_.constants[k[i]].name;
  return s + ")";
}

std::string GroundTask::actionName(const GroundAction& a) const {
  std::string s = domain_.actions[a.schema].name + "(";
  for (std::size_t i = 0; i < a.args.size(); ++i) s += (i ? ", " : "") + domain_.constants[a.args[i]].name;
  return s + ")";
}

int GroundTask::findAtom(const std::string& predicate, const std::vector<int>& args) const {
  int p = domain_.findPredicate(predicate);
  if (p < 0) return -1;
  std::vector<int> k{p};
  k.insert(k.end(), args.begin(), args.end());
  auto it = atom_index_.find(key(k));
  return it == atom_index_.end() ? -1 : it->second;
}

int GroundTask::findFunction(const std::string& function, const std::vector<int>& args) const {
  int f = domain_.findFunction(function);
  if (f < 0) return -1;
  std::vector<int> k{f};
  k.insert(k.end(), args.begin(), args.end());
  auto it = fn_index_.find(key(k));
  return it == fn_index_.end() ? -1 : it->second;
}

int GroundTask::findGroundAction(const std::string& name, const std::vector<int>& args) const {
  auto it = action_index_.find(name + key(args));
  return it == action_index_.end() ? -1 : it->second;
}

GroundAction GroundTask::instantiate(int schema, const std::vector<int>& args) const {
  int found = findGroundAction(domain_.actions[schema].name, args);
  if (found >= 0) return actions_[found];
  // Grounding dropped it: its precondition can never hold.
  GroundAction a;
  a.schema = schema;
  a.args = args;
  a.pre.nodes.push_back(CondNode{CondNode::Op::kFalse, 0, {}, {}, 0, 0});
  return a;
}

bool GroundTask::knownFalse(const KState& s, int atom) const {
  if (bit(s, kNegBits, atom)) return true;
  if (bit(s, kPos, atom)) return false;
  for (int p : atom_lcw_[atom]) {
    if (bit(s, kLcwBits, p)) return true;
  }
  return false;
}

bool GroundTask::resolve(const GroundTerm& t, const KState& s, int& constant) const {
  constant = t.is_fn ? s.values[t.id] : t.id;
  return constant >= 0;
}

int GroundTask::resolveDyn(int dyn, const KState& s) const {
  const DynAtom& da = dyn_atoms_[dyn];
  std::vector<int> k{da.predicate};
  for (const auto& g : da.args) {
    int c;
    if (!resolve(g, s, c)) return -1;
    k.push_back(c);
  }
  auto it = atom_index_.find(key(k));
  return it == atom_index_.end() ? -1 : it->second;
}

bool GroundTask::callExtern(int call_index, const KState& s) const {
  const ExternCall& call = calls_[call_index];
  thread_local std::vector<int> args;
  args.clear();
  for (const auto& g : call.args) {
    int c;
    if (!resolve(g, s, c)) return false;  // an argument whose value is not known
    args.push_back(c);
  }
  return callExternOn(call.extern_id, args);
}

const std::vector<GroundTask::ExternAssignment>* GroundTask::externAssignments(int call_index) const {
  if (assignments_done_.size() != calls_.size()) {
    assignments_done_.assign(calls_.size(), 0);
    assignments_.clear();
    assignments_.resize(calls_.size());
  }
  auto slot = static_cast<std::size_t>(call_index);
  if (assignments_done_[slot]) return assignments_[slot].get();
  assignments_done_[slot] = 1;
  const ExternCall& call = calls_[slot];
  if (!domain_.externs[call.extern_id].cached || externIsStatic(call_index)) return nullptr;
  std::size_t combos = 1;
  std::vector<std::size_t> fn_args;
  for (std::size_t i = 0; i < call.args.size(); ++i) {
    if (!call.args[i].is_fn) continue;
    fn_args.push_back(i);
    combos *= std::max<std::size_t>(1, fn_values_[call.args[i].id].size());
    if (combos > kMaxExternAssignments) return nullptr;
  }
  auto out = std::make_unique<std::vector<ExternAssignment>>();
  std::vector<int> args(call.args.size());
  for (std::size_t i = 0; i < call.args.size(); ++i) args[i] = call.args[i].is_fn ? -1 : call.args[i].id;
  std::vector<std::size_t> pick(fn_args.size(), 0);
  for (std::size_t n = 0; n < combos; ++n) {
    ExternAssignment a;
    bool complete = true;
    for (std::size_t k = 0; k < fn_args.size(); ++k) {
      const auto& values = fn_values_[call.args[fn_args[k]].id];
      if (values.empty()) {
        complete = false;
        break;
      }
      args[fn_args[k]] = values[pick[k]];
      a.emplace_back(call.args[fn_args[k]].id, values[pick[k]]);
    }
    if (complete && callExternOn(call.extern_id, args)) out->push_back(std::move(a));
    for (std::size_t k = 0; k < pick.size(); ++k) {  // next combination
      if (++pick[k] < fn_values_[call.args[fn_args[k]].id].size()) break;
      pick[k] = 0;
    }
  }
  assignments_[slot] = std::move(out);
  return assignments_[slot].get();
}

bool GroundTask::callExternOn(int extern_id, const std::vector<int>& args) const {
  std::vector<int> k{extern_id};
  k.insert(k.end(), args.begin(), args.end());
  const ExternDecl& decl = domain_.externs[extern_id];
  std::string ks = key(k);
  if (decl.cached) {
    auto it = extern_cache_.find(ks);
    if (it != extern_cache_.end()) {
      ++extern_hits_;
      ++extern_counts_[extern_id].second;
      return it->second;
    }
  }
  std::vector<std::string> names;
  names.reserve(args.size());
  for (int c : args) names.push_back(domain_.constants[c].name);
  auto start = std::chrono::steady_clock::now();
  bool answer = externs_->evaluate(decl.name, names);
  if (extern_slots_[extern_id]) extern_slots_[extern_id]->add(std::chrono::steady_clock::now() - start);
  ++extern_calls_;
  ++extern_counts_[extern_id].first;
  if (decl.cached) extern_cache_.emplace(std::move(ks), answer);
  return answer;
}

std::vector<std::pair<std::string, std::pair<std::int64_t, std::int64_t>>> GroundTask::externCountsByName() const {
  std::vector<std::pair<std::string, std::pair<std::int64_t, std::int64_t>>> out;
  for (std::size_t e = 0; e < domain_.externs.size(); ++e) out.emplace_back(domain_.externs[e].name, extern_counts_[e]);
  return out;
}

bool GroundTask::eval(const GroundCondition& c, int node, const KState& s) const {
  using Op = CondNode::Op;
  const CondNode& n = c.nodes[node];
  switch (n.op) {
    case Op::kTrue: return true;
    case Op::kFalse: return false;
    case Op::kPos: return bit(s, kPos, n.a);
    case Op::kNeg: return knownFalse(s, n.a);
    case Op::kWhether: return knownWhether(s, n.a);
    case Op::kPosDyn: {
      int a = resolveDyn(n.a, s);
      return a >= 0 && bit(s, kPos, a);
    }
    case Op::kNegDyn: {
      int a = resolveDyn(n.a, s);
      return a >= 0 && knownFalse(s, a);
    }
    case Op::kWhetherDyn: {
      int a = resolveDyn(n.a, s);
      return a >= 0 && knownWhether(s, a);
    }
    case Op::kValue: return s.values[n.a] >= 0 || bit(s, kValueBits, n.a);
    case Op::kEq:
    case Op::kNeq: {
      int x, y;
      if (!resolve(n.t1, s, x) || !resolve(n.t2, s, y)) return false;
      return (x == y) == (n.op == Op::kEq);
    }
    case Op::kExtern: return callExtern(n.a, s);
    case Op::kNot: return !eval(c, n.first, s);
    case Op::kAnd:
      for (int i = 0; i < n.count; ++i) {
        if (!eval(c, n.first + i, s)) return false;
      }
      return true;
    case Op::kOr:
      for (int i = 0; i < n.count; ++i) {
        if (eval(c, n.first + i, s)) return true;
      }
      return false;
  }
  return false;
}

bool GroundTask::holds(const GroundCondition& c, const KState& s) const { return eval(c, c.root, s); }

void GroundTask::collectEffects(const std::vector<GroundEffect>& effects, const KState& pre,
                                std::vector<const GroundEffect*>& out) const {
  for (const auto& e : effects) {
    if (e.kind == GroundEffect::Kind::kWhen) {
      if (holds(e.condition, pre)) collectEffects(e.body, pre, out);
    } else {
      out.push_back(&e);
    }
  }
}

bool GroundTask::apply(const GroundAction& a, const KState& s, KState& out) const {
  using K = GroundEffect::Kind;
  thread_local std::vector<const GroundEffect*> effects;
  effects.clear();
  collectEffects(a.effects, s, effects);
  out = s;
  // Values and dynamic atoms are resolved in the state before the action.
  auto target = [&](const GroundEffect& e) { return e.dyn ? resolveDyn(e.a, s) : e.a; };
  auto dropClauses = [&](int atom) {
    if (atom_clauses_[atom].empty() || out.xors.empty()) return;
    out.xors.erase(std::remove_if(out.xors.begin(), out.xors.end(),
                                  [&](int c) {
                                    const auto& cl = atom_clauses_[atom];
                                    return std::find(cl.begin(), cl.end(), c) != cl.end();
                                  }),
                   out.xors.end());
  };
  // Phases: deletes, then additions, then new exclusive-or clauses (so that
  // a clause added with a literal of its own is not dropped by that literal).
  for (int phase = 0; phase < 3; ++phase) {
    for (const GroundEffect* ep : effects) {
      const GroundEffect& e = *ep;
      bool is_del = e.kind == K::kDelPos || e.kind == K::kDelNeg || e.kind == K::kDelWhether ||
                    e.kind == K::kUnassign || e.kind == K::kDelValue || e.kind == K::kDelLcw;
      int want = is_del ? 0 : (e.kind == K::kAddXor ? 2 : 1);
      if (want != phase) continue;
      switch (e.kind) {
        case K::kAddPos:
        case K::kAddNeg:
        case K::kDelPos:
        case K::kDelNeg: {
          int atom = target(e);
          if (atom < 0) break;
          dropClauses(atom);
          if (e.kind == K::kAddPos) {
            setBit(out, kPos, atom, true);
            setBit(out, kNegBits, atom, false);
          } else if (e.kind == K::kAddNeg) {
            setBit(out, kNegBits, atom, true);
            setBit(out, kPos, atom, false);
          } else {
            setBit(out, e.kind == K::kDelPos ? kPos : kNegBits, atom, false);
          }
          break;
        }
        case K::kAddWhether: setBit(out, kWhetherBits, e.a, true); break;
        case K::kDelWhether: setBit(out, kWhetherBits, e.a, false); break;
        case K::kAssign: {
          int v;
          out.values[e.a] = resolve(e.value, s, v) ? v : -1;
          break;
        }
        case K::kUnassign: {
          int v;
          if (e.value.id < 0 && !e.value.is_fn) {
            out.values[e.a] = -1;
          } else if (resolve(e.value, s, v) && out.values[e.a] == v) {
            out.values[e.a] = -1;
          }
          break;
        }
        case K::kAddValue: setBit(out, kValueBits, e.a, true); break;
        case K::kDelValue: setBit(out, kValueBits, e.a, false); break;
        case K::kAddXor: {
          auto it = std::lower_bound(out.xors.begin(), out.xors.end(), e.a);
          if (it == out.xors.end() || *it != e.a) out.xors.insert(it, e.a);
          break;
        }
        case K::kAddLcw: setBit(out, kLcwBits, e.a, true); break;
        case K::kDelLcw: setBit(out, kLcwBits, e.a, false); break;
        case K::kWhen: break;
      }
    }
  }
  bool ok = infer(out);
  rehash(out);
  return ok;
}

bool GroundTask::infer(KState& s) const {
  // R1-R3 over the open exclusive-or clauses, to a fixed point.
  bool changed = !s.xors.empty();
  while (changed) {
    changed = false;
    for (std::size_t i = 0; i < s.xors.size();) {
      const Clause& c = clauses_[s.xors[i]];
      int trues = 0, falses = 0, unknown_lit = -1;
      for (Lit l : c.lits) {
        int a = litAtom(l);
        bool t = litNegative(l) ? knownFalse(s, a) : bit(s, kPos, a);
        bool f = litNegative(l) ? bit(s, kPos, a) : knownFalse(s, a);
        if (t) {
          ++trues;
        } else if (f) {
          ++falses;
        } else {
          unknown_lit = l;
        }
      }
      int n = static_cast<int>(c.lits.size());
      if ((c.exclusive && trues > 1) || falses == n) return false;  // R3
      if (!c.exclusive && trues >= 1) {  // an at-least-one clause is satisfied: nothing more follows
        s.xors.erase(s.xors.begin() + static_cast<std::ptrdiff_t>(i));
        continue;
      }
      auto setLit = [&](Lit l, bool value) {
        bool positive = litNegative(l) ? !value : value;
        setBit(s, kPos, litAtom(l), positive);
        setBit(s, kNegBits, litAtom(l), !positive);
      };
      if (trues == 1) {  // R1
        for (Lit l : c.lits) {
          int a = litAtom(l);
          bool t = litNegative(l) ? knownFalse(s, a) : bit(s, kPos, a);
          if (!t) setLit(l, false);
        }
      } else if (falses == n - 1) {  // R2
        setLit(unknown_lit, true);
      } else {
        ++i;
        continue;
      }
      s.xors.erase(s.xors.begin() + static_cast<std::ptrdiff_t>(i));  // resolved
      changed = true;
    }
  }
  // R7: known atoms leave Kw, known values leave Kv.
  std::size_t wa = words_per_region_atoms_;
  for (std::size_t w = 0; w < wa; ++w) {
    s.bits[region_offset_[kWhetherBits] + w] &=
        ~(s.bits[region_offset_[kPos] + w] | s.bits[region_offset_[kNegBits] + w]);
  }
  if (!lcw_patterns_.empty()) {
    for (int a = 0; a < numAtoms(); ++a) {
      if (bit(s, kWhetherBits, a) && knownFalse(s, a)) setBit(s, kWhetherBits, a, false);
    }
  }
  for (int f = 0; f < numFunctions(); ++f) {
    if (s.values[f] >= 0) setBit(s, kValueBits, f, false);
  }
  return true;
}

void GroundTask::rehash(KState& s) const {
  std::uint64_t h = 0x243f6a8885a308d3ULL;
  for (std::uint64_t w : s.bits) h = mix(h, w);
  for (std::int32_t v : s.values) h = mix(h, static_cast<std::uint64_t>(static_cast<std::uint32_t>(v)));
  for (int x : s.xors) h = mix(h, static_cast<std::uint64_t>(x) | (1ULL << 40));
  s.hash = static_cast<std::size_t>(h);
}

void GroundTask::branchPoints(const KState& s, std::vector<BranchPoint>& out) const {
  out.clear();
  for (std::size_t w = 0; w < words_per_region_atoms_; ++w) {
    std::uint64_t bits = s.bits[region_offset_[kWhetherBits] + w];
    while (bits) {
      int b = __builtin_ctzll(bits);
      bits &= bits - 1;
      out.push_back({false, static_cast<int>(w * 64) + b});
    }
  }
  for (std::size_t w = 0; w < words_fn_; ++w) {
    std::uint64_t bits = s.bits[region_offset_[kValueBits] + w];
    while (bits) {
      int b = __builtin_ctzll(bits);
      bits &= bits - 1;
      int f = static_cast<int>(w * 64) + b;
      if (finite_fn_[f]) out.push_back({true, f});
    }
  }
}

void GroundTask::branchOutcomes(const KState& s, const BranchPoint& b,
                                std::vector<std::pair<std::string, KState>>& out) const {
  out.clear();
  if (!b.on_value) {
    for (bool value : {true, false}) {
      KState child = s;
      setBit(child, kPos, b.id, value);
      setBit(child, kNegBits, b.id, !value);
      if (!infer(child)) continue;  // an outcome the exclusive-or knowledge rules out
      rehash(child);
      out.emplace_back(value ? "true" : "false", std::move(child));
    }
    return;
  }
  for (int v : fn_values_[b.id]) {
    KState child = s;
    child.values[b.id] = v;
    if (!infer(child)) continue;
    rehash(child);
    out.emplace_back(domain_.constants[v].name, std::move(child));
  }
}

std::string GroundTask::describe(const KState& s) const {
  std::string out;
  auto line = [&](const std::string& db, const std::string& what) { out += db + ": " + what + "\n"; };
  for (int a = 0; a < numAtoms(); ++a) {
    if (bit(s, kPos, a)) line("Kf", atomName(a));
    if (bit(s, kNegBits, a)) line("Kf", "!" + atomName(a));
    if (bit(s, kWhetherBits, a)) line("Kw", atomName(a));
  }
  for (int f = 0; f < numFunctions(); ++f) {
    if (s.values[f] >= 0) line("Kf", functionName(f) + " = " + constantName(s.values[f]));
    if (bit(s, kValueBits, f)) line("Kv", functionName(f));
  }
  for (int c : s.xors) {
    std::string lits;
    for (Lit l : clauses_[c].lits)
      lits += (lits.empty() ? "" : " | ") + std::string(litNegative(l) ? "!" : "") + atomName(litAtom(l));
    line(clauses_[c].exclusive ? "Kx" : "K(or)", lits);
  }
  for (std::size_t p = 0; p < lcw_patterns_.size(); ++p) {
    if (!bit(s, kLcwBits, static_cast<int>(p))) continue;
    const auto& pat = lcw_patterns_[p];
    std::string t = domain_.predicates[pat[0]].name + "(";
    for (std::size_t i = 1; i < pat.size(); ++i)
      t += (i > 1 ? ", " : "") + (pat[i] < 0 ? std::string("?") : constantName(pat[i]));
    line("LCW", t + ")");
  }
  return out;
}

}  // namespace kvp::knowledge

namespace kvp::knowledge {

TableExterns tableExterns(const Domain& domain, const Problem& problem) {
  TableExterns t;
  for (const auto& e : domain.externs) t.declare(e.name, e.arg_types.size());
  for (const auto& f : problem.extern_table) {
    std::vector<std::string> args;
    for (int c : f.args) args.push_back(domain.constants[c].name);
    t.addTrue(domain.externs[f.extern_id].name, std::move(args));
  }
  return t;
}

}  // namespace kvp::knowledge
