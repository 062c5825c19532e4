// PDDL (classical and contingent) translated to the knowledge level
// (docs/pddl.md). One file, over 700 lines, for one reason: the translation
// is one reader whose parts (typed lists, terms, conditions as knowledge
// queries, effects, the :init as initial knowledge) share its scope and
// symbol tables and are read best side by side; split by section they
// would all need the same private state.

#include "knowledge/pddl.h"

#include <algorithm>
#include <cctype>
#include <functional>
#include <optional>
#include <set>

#include "knowledge/scope.h"
#include "knowledge/sexp.h"

namespace kvp::knowledge {

namespace {

using detail::describe;
using detail::isVariable;
using detail::Sexp;

// --- the reader --------------------------------------------------------------

using detail::Scope;
using Var = detail::Scope::Var;

class PddlReader {
 public:
  explicit PddlReader(Domain& d) : d_(d) {}

  std::optional<Problem> read(const std::vector<Sexp>& top) {
    std::optional<Problem> problem;
    for (const Sexp& def : top) {
      if (!def.headed("define")) throw ParseError("expected '(define ...)', found " + describe(def), def.where);
      if (def.kids.size() < 2 || !def.kids[1].list || def.kids[1].kids.size() != 2 || def.kids[1].kids[0].list ||
          def.kids[1].kids[1].list) {
        throw ParseError("expected '(domain NAME)' or '(problem NAME)' after define", at(def, 1));
      }
      const Sexp& what = def.kids[1];
      if (what.kids[0].atom == "domain") {
        readDomain(def);
      } else if (what.kids[0].atom == "problem") {
        if (problem) throw ParseError("a file holds at most one problem (first one: " + problem->name + ")", def.where);
        problem = readProblem(def);
      } else {
        throw ParseError("expected 'domain' or 'problem', found '" + what.kids[0].atom + "'", what.kids[0].where);
      }
    }
    return problem;
  }

 private:
  Domain& d_;
  bool in_domain_ = false;

  static Location at(const Sexp& list, std::size_t i) { return i < list.kids.size() ? list.kids[i].where : list.where; }
  static const Sexp& kid(const Sexp& list, std::size_t i, const std::string& what) {
    if (i >= list.kids.size()) throw ParseError("expected " + what + " before ')'", list.where);
    return list.kids[i];
  }
  static const std::string& name(const Sexp& e, const std::string& what) {
    if (e.list || e.atom.empty() || e.atom[0] == '?' || e.atom[0] == ':') {
      throw ParseError("expected " + what + ", found " + describe(e), e.where);
    }
    return e.atom;
  }

  // --- typed lists: a b - t c - u d --------------------------------------
  struct Typed {
    const Sexp* item;
    const Sexp* type;  // null: object
  };
  static std::vector<Typed> typedList(const Sexp& list, std::size_t from) {
    std::vector<Typed> out;
    std::size_t pending = 0;
    for (std::size_t i = from; i < list.kids.size(); ++i) {
      const Sexp& e = list.kids[i];
      if (e.isAtom("-")) {
        if (i + 1 >= list.kids.size()) throw ParseError("expected a type after '-'", e.where);
        const Sexp& t = list.kids[++i];
        if (pending == 0) throw ParseError("'-' with no names before it", e.where);
        for (std::size_t k = out.size() - pending; k < out.size(); ++k) out[k].type = &t;
        pending = 0;
        continue;
      }
      if (e.list) throw ParseError("expected a name, found " + describe(e), e.where);
      out.push_back({&e, nullptr});
      ++pending;
    }
    return out;
  }

  int typeRef(const Sexp* t) {
    if (!t) return 0;
    if (t->headed("either")) throw UnsupportedError("'either' types are not supported", t->where);
    const std::string& n = name(*t, "a type name");
    if (n == "object") return 0;
    int id = d_.findType(n);
    if (id < 0) throw TypeError("unknown type '" + n + "'", t->where);
    return id;
  }

  void readTypes(const Sexp& sec) {
    auto items = typedList(sec, 1);
    std::vector<std::pair<int, const Sexp*>> parents;
    for (const auto& it : items) {
      const std::string& n = name(*it.item, "a type name");
      if (n == "object" || n == "any") continue;
      int id = d_.findType(n);
      if (id < 0) id = d_.addType({n, 0, it.item->where});
      parents.emplace_back(id, it.type);
    }
    for (const auto& [id, t] : parents) {
      if (!t) continue;
      int p = typeRef(t);
      if (p == id || d_.isSubtype(p, id))
        throw TypeError("cyclic type hierarchy at '" + d_.types[id].name + "'", t->where);
      d_.types[id].parent = p;
    }
  }

  void readConstants(const Sexp& sec) {
    for (const auto& it : typedList(sec, 1)) {
      const std::string& n = name(*it.item, "a constant name");
      int type = typeRef(it.type);
      int existing = d_.findConstant(n);
      if (existing >= 0 && d_.constants[existing].type == type) continue;  // a problem repeating a domain constant
      if (existing >= 0 && d_.constants[existing].type == 0) {
        d_.constants[existing].type = type;  // used in the domain before its declaration
        continue;
      }
      d_.addConstant({n, type, it.item->where});
    }
  }

  void readPredicates(const Sexp& sec) {
    for (std::size_t i = 1; i < sec.kids.size(); ++i) {
      const Sexp& p = sec.kids[i];
      if (!p.list || p.kids.empty())
        throw ParseError("expected a predicate such as (at ?x - place), found " + describe(p), p.where);
      const std::string& n = name(p.kids[0], "a predicate name");
      std::vector<int> types;
      for (const auto& it : typedList(p, 1)) {
        if (!isVariable(*it.item)) throw ParseError("expected a variable, found " + describe(*it.item), it.item->where);
        types.push_back(typeRef(it.type));
      }
      d_.addPredicate({n, std::move(types), p.kids[0].where});
    }
  }

  // Numeric functions may only carry action costs: they are declared, and
  // (increase (total-cost) ...) and (= (f ...) n) in :init are ignored; any
  // other use fails as an unknown predicate.
  void readFunctions(const Sexp& sec) {
    bool any = false;
    for (std::size_t i = 1; i < sec.kids.size(); ++i) {
      const Sexp& f = sec.kids[i];
      if (f.isAtom("-")) {
        const Sexp& t = kid(sec, ++i, "a function type");
        if (!t.isAtom("number")) throw UnsupportedError("object-valued functions are not supported", t.where);
        continue;
      }
      if (!f.list || f.kids.empty())
        throw ParseError("expected a function such as (total-cost), found " + describe(f), f.where);
      any = true;
    }
    if (any) d_.notes.push_back("numeric functions are ignored: action costs are not used");
  }

  // --- domain --------------------------------------------------------------
  void readDomain(const Sexp& def) {
    in_domain_ = true;
    d_.name = def.kids[1].kids[1].atom;
    d_.where = def.where;
    // Sections are read in dependency order (types, then constants, predicates
    // and functions, then actions): some benchmark files declare constants
    // before their types.
    auto rank = [](const std::string& h) {
      if (h == ":types") return 0;
      if (h == ":constants" || h == ":predicates" || h == ":functions") return 1;
      if (h == ":action" || h == ":sensor") return 2;
      return -1;  // checked in the first pass
    };
    for (int pass = 0; pass < 3; ++pass) {
      for (std::size_t i = 2; i < def.kids.size(); ++i) {
        int r = rank(def.kids[i].head());
        if (r == pass || (r < 0 && pass == 0)) readDomainSection(def.kids[i]);
      }
    }
  }

  void readDomainSection(const Sexp& sec) {
    {
      std::string h = sec.head();
      if (h == ":requirements") {
        for (std::size_t k = 1; k < sec.kids.size(); ++k) {
          const std::string& r = sec.kids[k].atom;
          if (r == ":durative-actions" || r == ":derived-predicates" || r == ":numeric-fluents" || r == ":fluents" ||
              r == ":timed-initial-literals" || r == ":preferences" || r == ":constraints" ||
              r == ":probabilistic-effects") {
            throw UnsupportedError("requirement " + r + " is not supported", sec.kids[k].where);
          }
        }
      } else if (h == ":types") {
        readTypes(sec);
      } else if (h == ":constants") {
        readConstants(sec);
      } else if (h == ":predicates") {
        readPredicates(sec);
      } else if (h == ":functions") {
        readFunctions(sec);
      } else if (h == ":action") {
        readAction(sec, false);
      } else if (h == ":sensor") {
        readAction(sec, true);
      } else if (h == ":derived" || h == ":durative-action" || h == ":constraints") {
        throw UnsupportedError(h + " is not supported", sec.where);
      } else {
        throw ParseError(
            "expected a domain section (:requirements, :types, :constants, :predicates, :functions, "
            ":action, :sensor), found " +
                describe(sec),
            sec.where);
      }
    }
  }

  void readAction(const Sexp& sec, bool sensor) {
    ActionDecl a;
    a.name = name(kid(sec, 1, "an action name"), "an action name");
    a.where = sec.kids[1].where;
    a.precondition.op = Formula::Op::kTrue;
    Scope scope;
    scope.slots = &a.slots;
    std::vector<const Sexp*> effects, observes;
    const Sexp* pre = nullptr;
    for (std::size_t i = 2; i < sec.kids.size(); ++i) {
      const Sexp& key = sec.kids[i];
      if (key.list || key.atom.empty() || key.atom[0] != ':') {
        throw ParseError("expected a keyword (:parameters, :precondition, :effect, :observe), found " + describe(key),
                         key.where);
      }
      const Sexp& val = kid(sec, ++i, "a value for " + key.atom);
      if (key.atom == ":parameters") {
        if (!val.list) throw ParseError("expected a parameter list, found " + describe(val), val.where);
        for (const auto& it : typedList(val, 0)) {
          if (!isVariable(*it.item))
            throw ParseError("expected a parameter such as ?x, found " + describe(*it.item), it.item->where);
          std::string v = it.item->atom;
          if (scope.find(v)) throw TypeError("duplicate parameter " + v + " in action " + a.name, it.item->where);
          int type = typeRef(it.type);
          scope.bind(v, type);
          a.params.push_back({v.substr(1), type, it.item->where});
        }
      } else if (key.atom == ":precondition" || (sensor && key.atom == ":condition")) {
        pre = &val;
      } else if (key.atom == ":effect") {
        effects.push_back(&val);
      } else if (key.atom == ":observe" || (sensor && key.atom == ":sensed")) {
        observes.push_back(&val);
      } else {
        throw ParseError("unknown action keyword " + key.atom +
                             " (expected :parameters, :precondition, :effect or "
                             ":observe)",
                         key.where);
      }
    }
    if (pre && !(pre->list && pre->kids.empty())) a.precondition = formula(*pre, scope, false);
    auto translateAll = [&] {
      a.effects.clear();
      candidates_.clear();
      shortcuts_.clear();
      for (const Sexp* e : effects) {
        if (e->list && e->kids.empty()) continue;
        // PDDL applies deletes before adds: the negative literals go first, so
        // that an action that deletes and adds p leaves p true.
        translateEffect(*e, scope, true, a.effects);
        translateEffect(*e, scope, false, a.effects);
      }
    };
    allow_shortcut_ = true;
    translateAll();
    // (when c ¬c) as an unconditional ¬c is exact only if no other effect may touch c.
    std::vector<const Atom*> touched;
    kfAtoms(a.effects, touched);
    bool clash = false;
    for (const Atom& sc : shortcuts_) {
      int n = 0;
      for (const Atom* t : touched) n += mayUnify(*t, sc) ? 1 : 0;
      clash = clash || n > 1;
    }
    if (clash) {
      allow_shortcut_ = false;
      translateAll();
    }
    correlate(a.effects);
    for (const Sexp* o : observes) observe(*o, scope, a.effects);
    d_.addAction(std::move(a));
  }

  void observe(const Sexp& e, Scope& s, std::vector<Effect>& out) {
    if (e.headed("and")) {
      for (std::size_t i = 1; i < e.kids.size(); ++i) observe(e.kids[i], s, out);
      return;
    }
    if (e.headed("not")) {
      observe(kid(e, 1, "an atom"), s, out);  // observing !p is observing p
      return;
    }
    Effect k;
    k.kind = Effect::Kind::kAtom;
    k.db = Database::kKw;
    k.where = e.where;
    k.atom = atom(e, s);
    out.push_back(std::move(k));
  }

  // --- terms and atoms -----------------------------------------------------
  int termType(const Term& t, const Scope& s) const {
    if (t.kind == Term::Kind::kConstant) return d_.constants[t.id].type;
    for (const auto& v : s.vars) {
      if (v.slot == t.id) return v.type;
    }
    return 0;
  }

  Term term(const Sexp& e, const Scope& s) {
    if (e.list) throw UnsupportedError("function terms are not supported, found " + describe(e), e.where);
    if (isVariable(e)) {
      const Var* v = s.find(e.atom);
      if (!v) throw TypeError("unbound variable " + e.atom, e.where);
      return Term::variable(v->slot, e.where);
    }
    int c = d_.findConstant(e.atom);
    if (c < 0 && in_domain_) {
      // Contingent-FF domains name problem objects in their actions: declare
      // the constant now; the problem's :objects gives it its type.
      c = d_.addConstant({e.atom, 0, e.where});
      d_.notes.push_back("constant '" + e.atom + "' is used in the domain but not declared there");
    }
    if (c < 0) throw TypeError("unknown constant '" + e.atom + "'", e.where);
    return Term::constant(c, e.where);
  }

  Atom atom(const Sexp& e, const Scope& s) {
    if (!e.list || e.kids.empty() || e.kids[0].list)
      throw ParseError("expected an atom such as (at ?x), found " + describe(e), e.where);
    const std::string& n = e.kids[0].atom;
    int p = d_.findPredicate(n);
    if (p < 0) throw TypeError("unknown predicate '" + n + "'", e.kids[0].where);
    Atom a{p, {}, e.where};
    for (std::size_t i = 1; i < e.kids.size(); ++i) a.args.push_back(term(e.kids[i], s));
    const auto& types = d_.predicates[p].arg_types;
    if (types.size() != a.args.size()) {
      throw TypeError("predicate '" + n + "' takes " + std::to_string(types.size()) + " argument(s), found " +
                          std::to_string(a.args.size()),
                      e.kids[0].where);
    }
    for (std::size_t i = 0; i < a.args.size(); ++i) {
      int have = termType(a.args[i], s);
      if (!d_.typesRelated(have, types[i])) {
        throw TypeError("argument " + std::to_string(i + 1) + " of predicate '" + n + "' must be of type " +
                            d_.types[types[i]].name + ", found " + e.kids[i + 1].atom + " of type " +
                            d_.types[have].name,
                        a.args[i].where);
      }
    }
    return a;
  }

  // --- formulas: a PDDL condition φ becomes the query "φ is known" -------------
  // With `negated`, the query "¬φ is known" (negation pushed to the literals).
  Formula formula(const Sexp& e, Scope& s, bool negated) {
    Formula f;
    f.where = e.where;
    if (!e.list || e.kids.empty() || e.kids[0].list) {
      throw ParseError("expected a condition such as (at ?x) or (and ...), found " + describe(e), e.where);
    }
    const std::string h = e.head();
    if (h == "and" || h == "or") {
      f.op = ((h == "and") != negated) ? Formula::Op::kAnd : Formula::Op::kOr;
      for (std::size_t i = 1; i < e.kids.size(); ++i) f.kids.push_back(formula(e.kids[i], s, negated));
      if (f.kids.empty()) {
        f.op = Formula::Op::kTrue;  // (and) is true; (or) is false
        if ((h == "or") != negated) return falseFormula(e.where);
      }
      return f;
    }
    if (h == "not") {
      if (e.kids.size() != 2) throw ParseError("'not' takes one condition", e.where);
      return formula(e.kids[1], s, !negated);
    }
    if (h == "imply") {
      if (e.kids.size() != 3) throw ParseError("'imply' takes two conditions", e.where);
      // a -> b  is  (or (not a) b)
      f.op = negated ? Formula::Op::kAnd : Formula::Op::kOr;
      f.kids.push_back(formula(e.kids[1], s, !negated));
      f.kids.push_back(formula(e.kids[2], s, negated));
      return f;
    }
    if (h == "forall" || h == "exists") {
      bool universal = (h == "forall") != negated;
      return quantified(e, s, universal ? Formula::Op::kForall : Formula::Op::kExists,
                        [&](Scope& inner) { return formula(kid(e, 2, "a condition"), inner, negated); });
    }
    if (h == "=") {
      if (e.kids.size() != 3) throw ParseError("'=' takes two terms", e.where);
      f.op = Formula::Op::kKnowEqual;
      f.negative = negated;
      f.lhs = term(e.kids[1], s);
      f.rhs = term(e.kids[2], s);
      return f;
    }
    if (h == "when" || h == "oneof" || h == "unknown") {
      throw ParseError("'" + h + "' is not a condition", e.where);
    }
    if (h == "<" || h == ">" || h == "<=" || h == ">=") {
      throw UnsupportedError("numeric comparisons are not supported ('" + h + "')", e.where);
    }
    f.op = Formula::Op::kKnowAtom;
    f.negative = negated;
    f.atom = atom(e, s);
    return f;
  }

  static Formula falseFormula(const Location& where) {
    Formula t;
    t.where = where;
    Formula f;
    f.op = Formula::Op::kNot;
    f.where = where;
    f.kids.push_back(t);
    return f;
  }

  // (forall (?x ?y - t) body) → nested quantifiers, one per variable.
  template <class Body>
  auto quantified(const Sexp& e, Scope& s, Formula::Op op, Body body) -> decltype(body(s)) {
    const Sexp& vars = kid(e, 1, "a variable list");
    if (!vars.list)
      throw ParseError("expected a variable list such as (?x - type), found " + describe(vars), vars.where);
    if (e.kids.size() != 3) throw ParseError("'" + e.head() + "' takes a variable list and one body", e.where);
    auto items = typedList(vars, 0);
    if (items.empty()) return body(s);
    std::vector<std::pair<int, int>> bound;  // slot, type
    for (const auto& it : items) {
      if (!isVariable(*it.item)) throw ParseError("expected a variable, found " + describe(*it.item), it.item->where);
      int type = typeRef(it.type);
      bound.emplace_back(s.bind(it.item->atom, type), type);
    }
    auto inner = body(s);
    s.vars.resize(s.vars.size() - items.size());
    for (std::size_t k = bound.size(); k-- > 0;)
      inner = wrap(op, bound[k].first, bound[k].second, e.where, std::move(inner));
    return inner;
  }

  static Formula wrap(Formula::Op op, int slot, int type, const Location& where, Formula body) {
    Formula f;
    f.op = op;
    f.var = slot;
    f.var_type = type;
    f.where = where;
    f.kids.push_back(std::move(body));
    return f;
  }
  static std::vector<Effect> wrap(Formula::Op, int slot, int type, const Location& where, std::vector<Effect> body) {
    if (body.empty()) return body;
    Effect f;
    f.kind = Effect::Kind::kForall;
    f.var = slot;
    f.var_type = type;
    f.where = where;
    f.body = std::move(body);
    return {std::move(f)};
  }

  // --- effects -------------------------------------------------------------
  // Translates the literals of one polarity (negative first, then positive).
  void translateEffect(const Sexp& e, Scope& s, bool negative_phase, std::vector<Effect>& out) {
    if (!e.list || e.kids.empty() || e.kids[0].list) {
      throw ParseError(
          "expected an effect such as (at ?x), (not ...), (and ...), (when ...) or (forall ...), found " + describe(e),
          e.where);
    }
    const std::string h = e.head();
    if (h == "and") {
      for (std::size_t i = 1; i < e.kids.size(); ++i) translateEffect(e.kids[i], s, negative_phase, out);
      return;
    }
    if (h == "forall") {
      ++forall_depth_;
      auto body = quantified(e, s, Formula::Op::kForall, [&](Scope& inner) {
        std::vector<Effect> b;
        translateEffect(kid(e, 2, "an effect"), inner, negative_phase, b);
        return b;
      });
      --forall_depth_;
      for (auto& x : body) out.push_back(std::move(x));
      return;
    }
    if (h == "when") {
      if (e.kids.size() != 3) throw ParseError("'when' takes a condition and an effect", e.where);
      std::vector<Literal> lits;
      literals(e.kids[2], s, lits);
      Formula known = formula(e.kids[1], s, false);
      Formula known_false = formula(e.kids[1], s, true);
      // (when c ¬c) makes ¬c hold whatever c was: unconditional.
      std::optional<Literal> cond_lit;
      {
        const Sexp& c = e.kids[1];
        bool neg = c.headed("not") && c.kids.size() == 2;
        const Sexp& inner = neg ? c.kids[1] : c;
        static const std::set<std::string> kConnectives = {"and",    "or",     "not", "imply",
                                                           "forall", "exists", "=",   "when"};
        if (inner.list && !inner.head().empty() && !kConnectives.count(inner.head())) {
          cond_lit = Literal{atom(inner, s), neg, inner.where};
        }
      }
      auto sameAtom = [](const Atom& a, const Atom& b) {
        if (a.predicate != b.predicate || a.args.size() != b.args.size()) return false;
        for (std::size_t i = 0; i < a.args.size(); ++i) {
          if (a.args[i].kind != b.args[i].kind || a.args[i].id != b.args[i].id) return false;
        }
        return true;
      };
      std::vector<Effect> adds, forget;
      bool all_complements = true;
      for (const auto& l : lits) {
        if (allow_shortcut_ && cond_lit && l.negative != cond_lit->negative && sameAtom(l.atom, cond_lit->atom)) {
          if (l.negative == negative_phase) {
            out.push_back(kfAtom(l.atom, l.negative, true, l.where));
            shortcuts_.push_back(l.atom);
          }
          continue;
        }
        all_complements = false;
        if (l.negative != negative_phase) continue;
        adds.push_back(kfAtom(l.atom, l.negative, true, l.where));
        // If the condition may hold but is not known to, the literal's
        // complement is no longer known (sound for unknown conditions).
        forget.push_back(kfAtom(l.atom, !l.negative, false, l.where));
      }
      if (adds.empty()) return;
      if (forall_depth_ == 0 && lits.size() == 1 && !all_complements) {
        const Sexp& c = e.kids[1];
        const Sexp& inner = c.headed("not") && c.kids.size() == 2 ? c.kids[1] : c;
        static const std::set<std::string> kConnectives = {"and",    "or",     "not", "imply",
                                                           "forall", "exists", "=",   "when"};
        if (inner.list && !inner.head().empty() && !kConnectives.count(inner.head())) {
          candidates_.push_back({atom(inner, s), &inner != &c, lits[0].atom, lits[0].negative, e.where});
        }
      }
      Effect maybe;
      maybe.kind = Effect::Kind::kWhen;
      maybe.where = e.where;
      Formula not_false;
      not_false.op = Formula::Op::kNot;
      not_false.where = e.where;
      not_false.kids.push_back(std::move(known_false));
      maybe.condition = std::move(not_false);
      maybe.body = std::move(forget);
      out.push_back(std::move(maybe));
      Effect sure;
      sure.kind = Effect::Kind::kWhen;
      sure.where = e.where;
      sure.condition = std::move(known);
      sure.body = std::move(adds);
      out.push_back(std::move(sure));
      return;
    }
    if (h == "increase" || h == "decrease" || h == "assign" || h == "scale-up" || h == "scale-down") {
      if (h == "increase" && e.kids.size() == 3 && e.kids[1].headed("total-cost")) return;  // action costs: ignored
      throw UnsupportedError("numeric effects are not supported ('" + h + "')", e.where);
    }
    if (h == "nondet") {
      // Contingent-FF's non-deterministic effect: afterwards the atom is unknown.
      if (e.kids.size() != 2) throw ParseError("'nondet' takes one atom", e.where);
      if (!negative_phase) return;
      const Sexp& target = e.kids[1].headed("not") ? kid(e.kids[1], 1, "an atom") : e.kids[1];
      Atom a = atom(target, s);
      out.push_back(kfAtom(a, false, false, e.where));
      out.push_back(kfAtom(a, true, false, e.where));
      return;
    }
    if (h == "oneof" || h == "or")
      throw UnsupportedError("non-deterministic effects ('" + h + "') are not supported", e.where);
    std::vector<Literal> lits;
    literals(e, s, lits);
    for (const auto& l : lits) {
      if (l.negative == negative_phase) out.push_back(kfAtom(l.atom, l.negative, true, l.where));
    }
  }

  struct Literal {
    Atom atom;
    bool negative;
    Location where;
  };

  // (when c l) with a literal condition, outside any forall: the candidates
  // for recording the correlation an unknown condition leaves behind.
  struct Correlation {
    Atom cond;
    bool cond_negative;
    Atom lit;
    bool lit_negative;
    Location where;
  };
  std::vector<Correlation> candidates_;
  int forall_depth_ = 0;
  bool allow_shortcut_ = true;
  std::vector<Atom> shortcuts_;  // atoms of (when c ¬c) translated as unconditional ¬c

  static bool mayUnify(const Atom& a, const Atom& b) {
    if (a.predicate != b.predicate) return false;
    for (std::size_t i = 0; i < a.args.size(); ++i) {
      const Term &x = a.args[i], &y = b.args[i];
      if (x.kind == Term::Kind::kConstant && y.kind == Term::Kind::kConstant && x.id != y.id) return false;
      if (x.kind == Term::Kind::kVariable && y.kind == Term::Kind::kVariable && x.id != y.id) {
        continue;  // two parameters may be bound to the same constant
      }
    }
    return true;
  }
  static void kfAtoms(const std::vector<Effect>& effects, std::vector<const Atom*>& out) {
    for (const auto& e : effects) {
      if (e.kind == Effect::Kind::kWhen || e.kind == Effect::Kind::kForall) {
        kfAtoms(e.body, out);
      } else if (e.kind == Effect::Kind::kAtom && e.db == Database::kKf) {
        out.push_back(&e.atom);
      }
    }
  }

  // If the condition c of (when c l) is unknown and l is known false before
  // the action, then afterwards l holds exactly when c does: Kx(l | ¬c)
  // records it (sensing l later reveals c). Sound only when the action
  // changes no atom c may denote and no other effect may touch l.
  void correlate(std::vector<Effect>& effects) {
    std::vector<Correlation> cands = std::move(candidates_);
    candidates_.clear();
    if (cands.empty()) return;
    std::vector<const Atom*> touched;
    kfAtoms(effects, touched);
    std::vector<Effect> extra;
    for (const auto& c : cands) {
      bool ok = true;
      int same = 0;
      for (const Atom* t : touched) {
        if (mayUnify(*t, c.cond)) ok = false;
        if (mayUnify(*t, c.lit)) ++same;
      }
      if (!ok || same != 2) continue;  // its own forget and add only
      Formula pre;
      pre.op = Formula::Op::kAnd;
      pre.where = c.where;
      Formula was;  // the literal's complement is known
      was.op = Formula::Op::kKnowAtom;
      was.atom = c.lit;
      was.negative = !c.lit_negative;
      was.where = c.where;
      pre.kids.push_back(was);
      for (bool neg : {false, true}) {  // the condition is unknown: !K(p) & !K(!p)
        Formula k;
        k.op = Formula::Op::kKnowAtom;
        k.atom = c.cond;
        k.negative = neg;
        k.where = c.where;
        Formula n;
        n.op = Formula::Op::kNot;
        n.where = c.where;
        n.kids.push_back(std::move(k));
        pre.kids.push_back(std::move(n));
      }
      Effect x;
      x.kind = Effect::Kind::kXor;
      x.db = Database::kKx;
      x.where = c.where;
      x.literals.emplace_back(c.lit, c.lit_negative);
      x.literals.emplace_back(c.cond, !c.cond_negative);
      Effect w;
      w.kind = Effect::Kind::kWhen;
      w.where = c.where;
      w.condition = std::move(pre);
      w.body.push_back(std::move(x));
      extra.push_back(std::move(w));
    }
    for (auto& e : extra) effects.push_back(std::move(e));
  }
  // The body of a `when`: literals joined by `and`.
  void literals(const Sexp& e, Scope& s, std::vector<Literal>& out) {
    if (e.headed("and")) {
      for (std::size_t i = 1; i < e.kids.size(); ++i) literals(e.kids[i], s, out);
      return;
    }
    if (e.headed("when") || e.headed("forall")) {
      throw UnsupportedError("'" + e.head() + "' inside a conditional effect is not supported", e.where);
    }
    if (e.headed("increase")) return;
    if (e.headed("not")) {
      out.push_back({atom(kid(e, 1, "an atom"), s), true, e.where});
      return;
    }
    if (e.headed("=")) throw UnsupportedError("equality is not an effect", e.where);
    out.push_back({atom(e, s), false, e.where});
  }

  static Effect kfAtom(const Atom& a, bool negative, bool add, const Location& where) {
    Effect k;
    k.kind = Effect::Kind::kAtom;
    k.db = Database::kKf;
    k.add = add;
    k.negative = negative;
    k.atom = a;
    k.where = where;
    return k;
  }

  // --- problem ---------------------------------------------------------------
  Problem readProblem(const Sexp& def) {
    in_domain_ = false;
    Problem p;
    p.name = def.kids[1].kids[1].atom;
    p.where = def.where;
    p.notes = d_.notes;
    const Sexp* init = nullptr;
    const Sexp* goal = nullptr;
    for (std::size_t i = 2; i < def.kids.size(); ++i) {
      const Sexp& sec = def.kids[i];
      std::string h = sec.head();
      if (h == ":domain") {
        p.domain = name(kid(sec, 1, "a domain name"), "a domain name");
        if (!d_.name.empty() && p.domain != d_.name) {
          p.notes.push_back("problem " + p.name + " names domain '" + p.domain + "', the domain read is '" + d_.name +
                            "'");
        }
      } else if (h == ":objects") {
        readConstants(sec);
      } else if (h == ":init") {
        init = &sec;
      } else if (h == ":goal") {
        goal = &kid(sec, 1, "a goal");
      } else if (h == ":requirements") {
      } else if (h == ":metric") {
        p.notes.push_back("the :metric is ignored");
      } else {
        throw ParseError(
            "expected a problem section (:domain, :objects, :init, :goal, :metric), found " + describe(sec), sec.where);
      }
    }
    if (init) readInit(*init, p);
    if (goal) {
      Scope scope;
      scope.slots = &p.goal_slots;
      p.goal = formula(*goal, scope, false);
    }
    return p;
  }

  using Key = std::vector<int>;  // predicate, then constants
  static Key keyOf(const Atom& a) {
    Key k{a.predicate};
    for (const auto& t : a.args) k.push_back(t.id);
    return k;
  }

  Atom groundAtom(const Sexp& e) {
    Scope none;
    int unused = 0;
    none.slots = &unused;
    return atom(e, none);
  }

  // Facts stated are known; atoms in `unknown`, `oneof` and `or` stay out of Kf;
  // every other atom is known false (the initial state is complete elsewhere).
  void readInit(const Sexp& sec, Problem& p) {
    std::set<Key> known, uncertain;
    std::vector<Effect> out;
    int dropped_or = 0, dropped_oneof = 0, used_or = 0;
    std::function<void(const Sexp&)> item = [&](const Sexp& e) {
      const std::string h = e.head();
      if (h == "and") {
        for (std::size_t i = 1; i < e.kids.size(); ++i) item(e.kids[i]);
      } else if (h == "=") {
        if (e.kids.size() == 3 && e.kids[1].list && !e.kids[1].head().empty() &&
            d_.findPredicate(e.kids[1].head()) < 0) {
          return;  // a numeric fact (action costs): ignored
        }
        throw UnsupportedError("equality facts in :init are not supported", e.where);
      } else if (h == "unknown") {
        uncertain.insert(keyOf(groundAtom(kid(e, 1, "an atom"))));
      } else if (h == "not") {
        Atom a = groundAtom(kid(e, 1, "an atom"));
        known.insert(keyOf(a));
        out.push_back(kfAtom(a, true, true, e.where));
      } else if (h == "oneof" || h == "or") {
        std::vector<std::pair<Atom, bool>> lits;
        bool literal_only = true;
        std::function<void(const Sexp&)> collect = [&](const Sexp& x) {
          if (x.headed("not") && x.kids.size() == 2 && !x.kids[1].head().empty() && x.kids[1].head() != "and" &&
              x.kids[1].head() != "or" && x.kids[1].head() != "oneof" && x.kids[1].head() != "not") {
            lits.emplace_back(groundAtom(x.kids[1]), true);
          } else if (x.headed("and") || x.headed("or") || x.headed("oneof") || x.headed("not")) {
            literal_only = false;
            for (std::size_t i = 1; i < x.kids.size(); ++i) collect(x.kids[i]);
          } else {
            lits.emplace_back(groundAtom(x), false);
          }
        };
        for (std::size_t i = 1; i < e.kids.size(); ++i) collect(e.kids[i]);
        for (const auto& l : lits) uncertain.insert(keyOf(l.first));
        if (h == "oneof" && literal_only && lits.size() >= 2) {
          Effect x;
          x.kind = Effect::Kind::kXor;
          x.db = Database::kKx;
          x.where = e.where;
          x.literals = std::move(lits);
          out.push_back(std::move(x));
        } else if (h == "oneof" && literal_only && lits.size() == 1) {
          uncertain.erase(keyOf(lits[0].first));
          known.insert(keyOf(lits[0].first));
          out.push_back(kfAtom(lits[0].first, lits[0].second, true, e.where));
        } else if (h == "or" && literal_only && lits.size() >= 2) {
          Effect x;  // at least one literal holds: R2/R3 apply, R1 does not
          x.kind = Effect::Kind::kXor;
          x.db = Database::kKx;
          x.exclusive = false;
          x.where = e.where;
          x.literals = std::move(lits);
          out.push_back(std::move(x));
          ++used_or;
        } else if (h == "or" && literal_only && lits.size() == 1) {
          uncertain.erase(keyOf(lits[0].first));
          known.insert(keyOf(lits[0].first));
          out.push_back(kfAtom(lits[0].first, lits[0].second, true, e.where));
        } else if (h == "or") {
          ++dropped_or;
        } else {
          ++dropped_oneof;
        }
      } else {
        Atom a = groundAtom(e);
        known.insert(keyOf(a));
        out.push_back(kfAtom(a, false, true, e.where));
      }
    };
    for (std::size_t i = 1; i < sec.kids.size(); ++i) item(sec.kids[i]);
    if (used_or > 0) {
      p.notes.push_back(std::to_string(used_or) +
                        " (or ...) clause(s) in :init are kept as at-least-one constraints: a literal "
                        "becomes known when all the others are known false, and an outcome that "
                        "falsifies them all is pruned (an action touching one of their atoms drops them)");
    }
    if (dropped_or > 0) {
      p.notes.push_back(std::to_string(dropped_or) +
                        " (or ...) clause(s) over non-literals in :init are not used: their atoms are "
                        "unknown initially (sound; knowledge is lost)");
    }
    if (dropped_oneof > 0) {
      p.notes.push_back(std::to_string(dropped_oneof) +
                        " (oneof ...) over non-literals in :init are not used: their "
                        "atoms are unknown initially");
    }
    // An atom stated both known and uncertain stays known (as stated).
    for (const auto& k : known) uncertain.erase(k);

    // Closing the world. A predicate with no uncertain atom and never the
    // target of a conditional effect gets an LCW pattern (knowledge about it
    // stays complete); the others get K(!p) for each atom neither stated
    // nor uncertain.
    std::set<int> uncertain_preds, conditional_preds;
    for (const auto& k : uncertain) uncertain_preds.insert(k[0]);
    bool nondet = false;
    for (const auto& a : d_.actions) nondet = nondet || hasNondet(a.effects);
    if (!uncertain.empty() || nondet) {
      for (const auto& a : d_.actions) markConditional(a.effects, false, conditional_preds);
    }
    const std::size_t kMaxExplicit = 200000;
    std::size_t explicit_count = 0;
    for (int pr = 0; pr < static_cast<int>(d_.predicates.size()); ++pr) {
      const auto& decl = d_.predicates[pr];
      if (!uncertain_preds.count(pr) && !conditional_preds.count(pr)) {
        Effect l;
        l.kind = Effect::Kind::kAtom;
        l.db = Database::kLcw;
        l.where = sec.where;
        l.atom.predicate = pr;
        l.atom.where = sec.where;
        for (std::size_t k = 0; k < decl.arg_types.size(); ++k) l.atom.args.push_back(Term::variable(-1, sec.where));
        out.push_back(std::move(l));
        continue;
      }
      std::vector<std::vector<int>> domains;
      std::size_t n = 1;
      for (int t : decl.arg_types) {
        domains.push_back(d_.constantsOf(t));
        n *= domains.back().size();
      }
      if (explicit_count + n > kMaxExplicit) {
        p.notes.push_back("predicate '" + decl.name +
                          "': too many atoms to list as known false; atoms not stated "
                          "are unknown initially");
        continue;
      }
      explicit_count += n;
      Key k(decl.arg_types.size() + 1, 0);
      k[0] = pr;
      for (std::size_t c = 0; c < n; ++c) {
        std::size_t rest = c;
        for (std::size_t j = domains.size(); j-- > 0;) {
          k[j + 1] = domains[j][rest % domains[j].size()];
          rest /= domains[j].size();
        }
        if (known.count(k) || uncertain.count(k)) continue;
        Atom a{pr, {}, sec.where};
        for (std::size_t j = 1; j < k.size(); ++j) a.args.push_back(Term::constant(k[j], sec.where));
        out.push_back(kfAtom(a, true, true, sec.where));
      }
    }
    p.init = std::move(out);
  }

  // Predicates an effect may make unknown: targets of conditional effects
  // and of `nondet` (the only deletes the translation emits).
  static void markConditional(const std::vector<Effect>& effects, bool inside, std::set<int>& out) {
    for (const auto& e : effects) {
      if (e.kind == Effect::Kind::kWhen) {
        markConditional(e.body, true, out);
      } else if (e.kind == Effect::Kind::kForall) {
        markConditional(e.body, inside, out);
      } else if ((inside || !e.add) && e.kind == Effect::Kind::kAtom) {
        out.insert(e.atom.predicate);
      }
    }
  }
  static bool hasNondet(const std::vector<Effect>& effects) {
    for (const auto& e : effects) {
      if (e.kind == Effect::Kind::kForall && hasNondet(e.body)) return true;
      if (e.kind == Effect::Kind::kAtom && !e.add) return true;
    }
    return false;
  }
};

}  // namespace

bool looksLikePddl(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    if (std::isspace(static_cast<unsigned char>(text[i]))) {
      ++i;
    } else if (text[i] == ';') {
      while (i < text.size() && text[i] != '\n') ++i;
    } else {
      break;
    }
  }
  if (i >= text.size() || text[i] != '(') return false;
  ++i;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  std::string word;
  while (i < text.size() && std::isalpha(static_cast<unsigned char>(text[i])) && word.size() < 6) {
    word.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(text[i++]))));
  }
  if (word != "define") return false;
  return i >= text.size() || !(std::isalnum(static_cast<unsigned char>(text[i])) || text[i] == '-' || text[i] == '_');
}

std::optional<Problem> parsePddlInto(Domain& domain, std::string_view text, const std::string& file) {
  std::vector<Sexp> top = detail::readSexps(text, file);
  return PddlReader(domain).read(top);
}

}  // namespace kvp::knowledge
