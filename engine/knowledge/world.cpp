#include "knowledge/world.h"

#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "knowledge/parser.h"
#include "knowledge/search/search_common.h"
#include "knowledge/sexp.h"
#include "knowledge/validate.h"

namespace kvp::knowledge {

namespace {

using detail::describe;
using detail::isVariable;
using detail::Sexp;

// --- ground formulas and effects ---------------------------------------------

struct GF {
  enum class Op : std::uint8_t { kTrue, kFalse, kAtom, kNot, kAnd, kOr };
  Op op = Op::kTrue;
  int atom = -1;
  std::vector<GF> kids;
};

using Bits = std::vector<std::uint64_t>;

inline bool test(const Bits& b, int i) { return (b[static_cast<std::size_t>(i) >> 6] >> (i & 63)) & 1u; }
inline void put(Bits& b, int i, bool on) {
  std::uint64_t m = std::uint64_t{1} << (i & 63);
  auto& w = b[static_cast<std::size_t>(i) >> 6];
  w = on ? (w | m) : (w & ~m);
}

bool eval(const GF& f, const Bits& s) {
  switch (f.op) {
    case GF::Op::kTrue: return true;
    case GF::Op::kFalse: return false;
    case GF::Op::kAtom: return test(s, f.atom);
    case GF::Op::kNot: return !eval(f.kids[0], s);
    case GF::Op::kAnd:
      for (const auto& k : f.kids) {
        if (!eval(k, s)) return false;
      }
      return true;
    case GF::Op::kOr:
      for (const auto& k : f.kids) {
        if (eval(k, s)) return true;
      }
      return false;
  }
  return false;
}

// Three-valued: 0 false, 1 true, 2 not yet decided (an unassigned atom).
int eval3(const GF& f, const std::vector<std::int8_t>& v) {
  switch (f.op) {
    case GF::Op::kTrue: return 1;
    case GF::Op::kFalse: return 0;
    case GF::Op::kAtom: return v[f.atom];
    case GF::Op::kNot: {
      int k = eval3(f.kids[0], v);
      return k == 2 ? 2 : 1 - k;
    }
    case GF::Op::kAnd: {
      int r = 1;
      for (const auto& k : f.kids) {
        int x = eval3(k, v);
        if (x == 0) return 0;
        if (x == 2) r = 2;
      }
      return r;
    }
    case GF::Op::kOr: {
      int r = 0;
      for (const auto& k : f.kids) {
        int x = eval3(k, v);
        if (x == 1) return 1;
        if (x == 2) r = 2;
      }
      return r;
    }
  }
  return 2;
}

void atomsOf(const GF& f, std::vector<int>& out) {
  if (f.op == GF::Op::kAtom) out.push_back(f.atom);
  for (const auto& k : f.kids) atomsOf(k, out);
}

struct GEffect {
  GF cond;
  std::vector<int> add, del, nondet;
};

struct GAction {
  std::string name;  // "move(p1, p2)"
  std::string schema;
  std::vector<std::string> args;
  GF pre;
  std::vector<GEffect> effects;
  std::vector<int> observe;
  bool has_nondet = false;
};

// --- the lifted model ----------------------------------------------------------

struct Schema {
  std::string name;
  std::vector<std::pair<std::string, int>> params;  // variable (with '?'), type
  const Sexp* pre = nullptr;
  std::vector<const Sexp*> effects, observes;
  Location where;
};

struct Object {
  std::string name;
  int type = 0;
};

}  // namespace

struct detail::WorldData {
  std::vector<Sexp> domain_top, problem_top;  // owned; the pointers below point into them
  std::vector<std::string> type_names{"object"};
  std::vector<int> type_parent{-1};
  std::unordered_map<std::string, int> type_index{{"object", 0}};
  std::vector<Object> objects;
  std::unordered_map<std::string, int> object_index;
  std::unordered_map<std::string, int> arity;  // predicates
  std::vector<Schema> schemas;
  std::unordered_map<std::string, int> schema_index;
  std::vector<const Sexp*> init;  // flattened items of :init
  const Sexp* goal = nullptr;
  std::string problem_name;

  bool isA(int type, int super) const {
    for (int t = type; t >= 0; t = type_parent[t]) {
      if (t == super) return true;
    }
    return false;
  }
};

namespace {

using Impl = detail::WorldData;

std::vector<std::pair<const Sexp*, const Sexp*>> typedList(const Sexp& list, std::size_t from) {
  std::vector<std::pair<const Sexp*, const Sexp*>> out;
  std::size_t pending = 0;
  for (std::size_t i = from; i < list.kids.size(); ++i) {
    const Sexp& e = list.kids[i];
    if (e.isAtom("-")) {
      if (i + 1 >= list.kids.size() || pending == 0) throw ParseError("'-' without names or a type", e.where);
      const Sexp& t = list.kids[++i];
      for (std::size_t k = out.size() - pending; k < out.size(); ++k) out[k].second = &t;
      pending = 0;
      continue;
    }
    if (e.list) throw ParseError("expected a name, found " + describe(e), e.where);
    out.emplace_back(&e, nullptr);
    ++pending;
  }
  return out;
}

int typeRef(Impl& m, const Sexp* t, bool declare) {
  if (!t) return 0;
  if (t->list) throw UnsupportedError("'either' types are not supported", t->where);
  auto it = m.type_index.find(t->atom);
  if (it != m.type_index.end()) return it->second;
  if (!declare) throw TypeError("unknown type '" + t->atom + "'", t->where);
  m.type_index[t->atom] = static_cast<int>(m.type_names.size());
  m.type_names.push_back(t->atom);
  m.type_parent.push_back(0);
  return static_cast<int>(m.type_names.size()) - 1;
}

void addObjects(Impl& m, const Sexp& sec) {
  for (const auto& [item, type] : typedList(sec, 1)) {
    int t = typeRef(m, type, true);
    auto it = m.object_index.find(item->atom);
    if (it != m.object_index.end()) {
      if (m.objects[it->second].type == 0) m.objects[it->second].type = t;
      continue;
    }
    m.object_index[item->atom] = static_cast<int>(m.objects.size());
    m.objects.push_back({item->atom, t});
  }
}

void readDomain(Impl& m, const Sexp& def) {
  std::vector<const Sexp*> actions;
  for (std::size_t i = 2; i < def.kids.size(); ++i) {
    const Sexp& sec = def.kids[i];
    const std::string h = sec.head();
    if (h == ":types") {
      std::vector<std::pair<int, const Sexp*>> parents;
      for (const auto& [item, type] : typedList(sec, 1)) {
        if (item->atom == "object") continue;
        parents.emplace_back(typeRef(m, item, true), type);
      }
      for (const auto& [id, type] : parents) {
        if (!type) continue;
        int p = typeRef(m, type, true);
        if (m.isA(p, id)) throw TypeError("cyclic type hierarchy at '" + m.type_names[id] + "'", type->where);
        m.type_parent[id] = p;
      }
    } else if (h == ":constants") {
      addObjects(m, sec);
    } else if (h == ":predicates") {
      for (std::size_t k = 1; k < sec.kids.size(); ++k) {
        const Sexp& p = sec.kids[k];
        if (!p.list || p.kids.empty() || p.kids[0].list) throw ParseError("expected a predicate", p.where);
        m.arity[p.kids[0].atom] = static_cast<int>(typedList(p, 1).size());
      }
    } else if (h == ":action" || h == ":sensor") {
      actions.push_back(&sec);
    } else if (h == ":requirements" || h == ":functions") {
    } else {
      throw UnsupportedError("domain section " + describe(sec) + " is not handled by the world model", sec.where);
    }
  }
  for (const Sexp* sec : actions) {
    bool sensor = sec->head() == ":sensor";
    Schema s;
    if (sec->kids.size() < 2 || sec->kids[1].list) throw ParseError("expected an action name", sec->where);
    s.name = sec->kids[1].atom;
    s.where = sec->kids[1].where;
    for (std::size_t i = 2; i + 1 < sec->kids.size(); i += 2) {
      const std::string& key = sec->kids[i].atom;
      const Sexp& val = sec->kids[i + 1];
      if (key == ":parameters") {
        for (const auto& [item, type] : typedList(val, 0)) s.params.emplace_back(item->atom, typeRef(m, type, false));
      } else if (key == ":precondition" || (sensor && key == ":condition")) {
        s.pre = &val;
      } else if (key == ":effect") {
        s.effects.push_back(&val);
      } else if (key == ":observe" || (sensor && key == ":sensed")) {
        s.observes.push_back(&val);
      } else {
        throw ParseError("unknown action keyword " + key, sec->kids[i].where);
      }
    }
    m.schema_index[s.name] = static_cast<int>(m.schemas.size());
    m.schemas.push_back(std::move(s));
  }
}

void readProblem(Impl& m, const Sexp& def) {
  m.problem_name = def.kids[1].kids[1].atom;
  for (std::size_t i = 2; i < def.kids.size(); ++i) {
    const Sexp& sec = def.kids[i];
    const std::string h = sec.head();
    if (h == ":objects") {
      addObjects(m, sec);
    } else if (h == ":init") {
      std::function<void(const Sexp&)> flat = [&](const Sexp& e) {
        if (e.headed("and")) {
          for (std::size_t k = 1; k < e.kids.size(); ++k) flat(e.kids[k]);
        } else {
          m.init.push_back(&e);
        }
      };
      for (std::size_t k = 1; k < sec.kids.size(); ++k) flat(sec.kids[k]);
    } else if (h == ":goal") {
      if (sec.kids.size() != 2) throw ParseError("':goal' takes one condition", sec.where);
      m.goal = &sec.kids[1];
    }
  }
}

// --- grounding, per validation ---------------------------------------------------

using Bindings = std::vector<std::pair<std::string, int>>;  // variable -> object

class Grounder {
 public:
  explicit Grounder(const Impl& m) : m_(m) {}

  int numAtoms() const { return static_cast<int>(names_.size()); }
  const std::string& atomName(int a) const { return names_[a]; }

  int intern(const std::string& name) {
    auto [it, fresh] = index_.emplace(name, static_cast<int>(names_.size()));
    if (fresh) names_.push_back(name);
    return it->second;
  }

  int object(const Sexp& e, const Bindings& b) const {
    if (e.list) throw UnsupportedError("function terms are not supported, found " + describe(e), e.where);
    if (isVariable(e)) {
      for (auto it = b.rbegin(); it != b.rend(); ++it) {
        if (it->first == e.atom) return it->second;
      }
      throw TypeError("unbound variable " + e.atom, e.where);
    }
    auto it = m_.object_index.find(e.atom);
    if (it == m_.object_index.end()) throw TypeError("unknown constant '" + e.atom + "'", e.where);
    return it->second;
  }

  int atom(const Sexp& e, const Bindings& b) {
    if (!e.list || e.kids.empty() || e.kids[0].list)
      throw ParseError("expected an atom, found " + describe(e), e.where);
    const std::string& pred = e.kids[0].atom;
    auto ar = m_.arity.find(pred);
    if (ar == m_.arity.end()) throw TypeError("unknown predicate '" + pred + "'", e.kids[0].where);
    if (ar->second != static_cast<int>(e.kids.size()) - 1) {
      throw TypeError("predicate '" + pred + "' takes " + std::to_string(ar->second) + " argument(s)", e.where);
    }
    std::string n = pred + "(";
    for (std::size_t i = 1; i < e.kids.size(); ++i) n += (i > 1 ? ", " : "") + m_.objects[object(e.kids[i], b)].name;
    return intern(n + ")");
  }

  GF formula(const Sexp& e, Bindings& b) {
    GF f;
    if (!e.list || e.kids.empty() || e.kids[0].list) {
      throw ParseError("expected a condition, found " + describe(e), e.where);
    }
    const std::string h = e.head();
    if (h == "and" || h == "or") {
      f.op = h == "and" ? GF::Op::kAnd : GF::Op::kOr;
      for (std::size_t i = 1; i < e.kids.size(); ++i) f.kids.push_back(formula(e.kids[i], b));
      return f;
    }
    if (h == "not") {
      if (e.kids.size() != 2) throw ParseError("'not' takes one condition", e.where);
      f.op = GF::Op::kNot;
      f.kids.push_back(formula(e.kids[1], b));
      return f;
    }
    if (h == "imply") {
      if (e.kids.size() != 3) throw ParseError("'imply' takes two conditions", e.where);
      f.op = GF::Op::kOr;
      GF n;
      n.op = GF::Op::kNot;
      n.kids.push_back(formula(e.kids[1], b));
      f.kids.push_back(std::move(n));
      f.kids.push_back(formula(e.kids[2], b));
      return f;
    }
    if (h == "forall" || h == "exists") {
      f.op = h == "forall" ? GF::Op::kAnd : GF::Op::kOr;
      quantify(e, b, [&] { f.kids.push_back(formula(e.kids[2], b)); });
      return f;
    }
    if (h == "=") {
      if (e.kids.size() != 3) throw ParseError("'=' takes two terms", e.where);
      f.op = object(e.kids[1], b) == object(e.kids[2], b) ? GF::Op::kTrue : GF::Op::kFalse;
      return f;
    }
    f.op = GF::Op::kAtom;
    f.atom = atom(e, b);
    return f;
  }

  // Binds the variables of (forall|exists (vars) body) to every combination
  // of objects of their types and calls `body` for each.
  template <class Body>
  void quantify(const Sexp& e, Bindings& b, Body body) {
    if (e.kids.size() != 3 || !e.kids[1].list)
      throw ParseError("'" + e.head() + "' takes (variables) and a body", e.where);
    auto vars = typedList(e.kids[1], 0);
    std::function<void(std::size_t)> rec = [&](std::size_t i) {
      if (i == vars.size()) {
        body();
        return;
      }
      int type = 0;
      if (vars[i].second) {
        auto it = m_.type_index.find(vars[i].second->atom);
        if (it == m_.type_index.end())
          throw TypeError("unknown type '" + vars[i].second->atom + "'", vars[i].second->where);
        type = it->second;
      }
      for (int o = 0; o < static_cast<int>(m_.objects.size()); ++o) {
        if (!m_.isA(m_.objects[o].type, type)) continue;
        b.emplace_back(vars[i].first->atom, o);
        rec(i + 1);
        b.pop_back();
      }
    };
    rec(0);
  }

  void effect(const Sexp& e, Bindings& b, const GF& cond, GAction& out) {
    if (!e.list || e.kids.empty() || e.kids[0].list)
      throw ParseError("expected an effect, found " + describe(e), e.where);
    const std::string h = e.head();
    if (h == "and") {
      for (std::size_t i = 1; i < e.kids.size(); ++i) effect(e.kids[i], b, cond, out);
      return;
    }
    if (h == "forall") {
      quantify(e, b, [&] { effect(e.kids[2], b, cond, out); });
      return;
    }
    if (h == "when") {
      if (e.kids.size() != 3) throw ParseError("'when' takes a condition and an effect", e.where);
      GF c;
      c.op = GF::Op::kAnd;
      if (cond.op != GF::Op::kTrue) c.kids.push_back(cond);
      c.kids.push_back(formula(e.kids[1], b));
      effect(e.kids[2], b, c, out);
      return;
    }
    if (h == "increase" || h == "decrease" || h == "assign" || h == "scale-up" || h == "scale-down") {
      if (h == "increase" && e.kids.size() == 3 && e.kids[1].headed("total-cost")) return;
      throw UnsupportedError("numeric effects are not supported ('" + h + "')", e.where);
    }
    if (h == "oneof" || h == "or") {
      throw UnsupportedError("non-deterministic effects ('" + h + "') are not supported", e.where);
    }
    GEffect g;
    g.cond = cond;
    if (h == "nondet") {
      if (e.kids.size() != 2) throw ParseError("'nondet' takes one atom", e.where);
      const Sexp& t = e.kids[1].headed("not") ? e.kids[1].kids.at(1) : e.kids[1];
      g.nondet.push_back(atom(t, b));
      out.has_nondet = true;
    } else if (h == "not") {
      if (e.kids.size() != 2) throw ParseError("'not' takes one atom", e.where);
      g.del.push_back(atom(e.kids[1], b));
    } else {
      g.add.push_back(atom(e, b));
    }
    out.effects.push_back(std::move(g));
  }

  void observe(const Sexp& e, Bindings& b, std::vector<int>& out) {
    if (e.headed("and")) {
      for (std::size_t i = 1; i < e.kids.size(); ++i) observe(e.kids[i], b, out);
    } else if (e.headed("not") && e.kids.size() == 2) {
      observe(e.kids[1], b, out);
    } else {
      out.push_back(atom(e, b));
    }
  }

  // The ground action a plan node names, or an error message in `error`.
  std::optional<GAction> action(const std::string& text, std::string& error) {
    std::string name;
    std::vector<std::string> args;
    if (!splitGroundName(text, name, args)) {
      error = "cannot read the action '" + text + "'";
      return std::nullopt;
    }
    auto it = m_.schema_index.find(name);
    if (it == m_.schema_index.end()) {
      error = "the domain has no action '" + name + "'";
      return std::nullopt;
    }
    const Schema& s = m_.schemas[it->second];
    if (args.size() != s.params.size()) {
      error = "action '" + name + "' takes " + std::to_string(s.params.size()) + " argument(s), the plan gives " +
              std::to_string(args.size());
      return std::nullopt;
    }
    Bindings b;
    GAction a;
    a.name = name + "(";
    for (std::size_t i = 0; i < args.size(); ++i) {
      auto o = m_.object_index.find(args[i]);
      if (o == m_.object_index.end()) {
        error = "argument " + std::to_string(i + 1) + " of '" + text + "': no object '" + args[i] + "'";
        return std::nullopt;
      }
      if (!m_.isA(m_.objects[o->second].type, s.params[i].second)) {
        error = "argument " + std::to_string(i + 1) + " of '" + text + "': '" + args[i] + "' is not a " +
                m_.type_names[s.params[i].second];
        return std::nullopt;
      }
      b.emplace_back(s.params[i].first, o->second);
      a.name += (i ? ", " : "") + args[i];
      a.args.push_back(args[i]);
    }
    a.name += ")";
    a.schema = name;
    if (s.pre && !(s.pre->list && s.pre->kids.empty())) a.pre = formula(*s.pre, b);
    GF always;
    for (const Sexp* e : s.effects) {
      if (!(e->list && e->kids.empty())) effect(*e, b, always, a);
    }
    for (const Sexp* o : s.observes) observe(*o, b, a.observe);
    return a;
  }

 private:
  const Impl& m_;
  std::unordered_map<std::string, int> index_;
  std::vector<std::string> names_;
};

// Why `f` is false in `s`: the first false literal of a conjunction.
std::string whyFalse(const GF& f, const Bits& s, const Grounder& g) {
  if (f.op == GF::Op::kAtom) return g.atomName(f.atom) + " is false";
  if (f.op == GF::Op::kNot && f.kids[0].op == GF::Op::kAtom) return g.atomName(f.kids[0].atom) + " is true";
  if (f.op == GF::Op::kAnd) {
    for (const auto& k : f.kids) {
      if (!eval(k, s)) return whyFalse(k, s, g);
    }
  }
  return "a disjunction or quantified condition is false";
}

// --- the initial worlds ---------------------------------------------------------

struct Constraint {
  bool exactly_one = false;  // oneof; otherwise or
  std::vector<GF> kids;
};

struct InitialWorlds {
  std::vector<Bits> worlds;
  std::int64_t count = 0;
  std::vector<int> free;  // the atoms that vary
  bool too_many = false;
  bool consistent = true;  // the stated facts contradict no constraint
};

// What :init says, ground.
struct InitSpec {
  std::vector<Constraint> cons;
  std::vector<int> known_true, known_false, mentioned;
};

InitSpec readInit(const Impl& m, Grounder& g) {
  InitSpec spec;
  Bindings none;
  for (const Sexp* e : m.init) {
    const std::string h = e->head();
    if (h == "not") {
      if (e->kids.size() != 2) throw ParseError("'not' takes one atom", e->where);
      spec.known_false.push_back(g.atom(e->kids[1], none));
    } else if (h == "unknown") {
      if (e->kids.size() != 2) throw ParseError("'unknown' takes one atom", e->where);
      spec.mentioned.push_back(g.atom(e->kids[1], none));
    } else if (h == "oneof" || h == "or") {
      Constraint c;
      c.exactly_one = h == "oneof";
      for (std::size_t i = 1; i < e->kids.size(); ++i) {
        c.kids.push_back(g.formula(e->kids[i], none));
        atomsOf(c.kids.back(), spec.mentioned);
      }
      spec.cons.push_back(std::move(c));
    } else if (h == "=") {
      if (e->kids.size() == 3 && e->kids[1].list && !m.arity.count(e->kids[1].head())) continue;  // action costs
      throw UnsupportedError("equality facts in :init are not supported", e->where);
    } else {
      spec.known_true.push_back(g.atom(*e, none));
    }
  }
  return spec;
}

// Every assignment to the free atoms that satisfies the constraints, by
// backtracking (a constraint is checked as soon as one of its atoms is set).
InitialWorlds enumerate(const InitSpec& spec, int n, int words, std::int64_t max, bool store) {
  const auto& cons = spec.cons;
  std::vector<std::int8_t> val(static_cast<std::size_t>(n), 0);
  std::vector<bool> fixed(static_cast<std::size_t>(n), false);
  for (int a : spec.known_true) val[a] = 1, fixed[a] = true;
  for (int a : spec.known_false) fixed[a] = true;
  InitialWorlds out;
  std::vector<bool> seen(static_cast<std::size_t>(n), false);
  for (int a : spec.mentioned) {
    if (!fixed[a] && !seen[a]) {
      seen[a] = true;
      out.free.push_back(a);
      val[a] = 2;
    }
  }
  std::vector<std::vector<int>> watch(static_cast<std::size_t>(n));
  for (int c = 0; c < static_cast<int>(cons.size()); ++c) {
    std::vector<int> atoms;
    for (const auto& k : cons[c].kids) atomsOf(k, atoms);
    std::sort(atoms.begin(), atoms.end());
    atoms.erase(std::unique(atoms.begin(), atoms.end()), atoms.end());
    for (int a : atoms) watch[a].push_back(c);
  }
  auto violated = [&](const Constraint& c) {
    int yes = 0, open = 0;
    for (const auto& k : c.kids) {
      int x = eval3(k, val);
      yes += x == 1;
      open += x == 2;
    }
    return (c.exactly_one && yes > 1) || (yes == 0 && open == 0);
  };
  for (const auto& c : cons) {
    if (violated(c)) out.consistent = false;
  }
  if (!out.consistent) return out;
  std::int64_t count = 0, steps = 0;
  const std::int64_t budget = 64 * max + 1'000'000;
  std::function<bool(std::size_t)> rec = [&](std::size_t i) -> bool {
    if (++steps > budget) return false;
    if (i == out.free.size()) {
      if (++count > max) return false;
      if (store) {
        Bits b(static_cast<std::size_t>(words), 0);
        for (int a = 0; a < n; ++a) {
          if (val[a] == 1) put(b, a, true);
        }
        out.worlds.push_back(std::move(b));
      }
      return true;
    }
    int a = out.free[i];
    for (std::int8_t v : {std::int8_t{0}, std::int8_t{1}}) {
      val[a] = v;
      bool ok = true;
      for (int c : watch[a]) {
        if (violated(cons[c])) {
          ok = false;
          break;
        }
      }
      if (ok && !rec(i + 1)) {
        val[a] = 2;
        return false;
      }
    }
    val[a] = 2;
    return true;
  };
  if (!rec(0)) {
    out.too_many = true;
    out.worlds.clear();
  }
  out.count = out.too_many ? -1 : count;
  return out;
}

// --- running the plan ---------------------------------------------------------------

// The states after `a` in `s`: conditions read before the action, deletes
// before adds, and one state per outcome of the `nondet` atoms (at most
// 2^20). Returns the number of states it added to `out`.
std::size_t successors(const GAction& a, const Bits& s, std::vector<Bits>& out) {
  Bits t = s;
  std::vector<int> forks;
  std::vector<const GEffect*> fire;
  for (const auto& e : a.effects) {
    if (eval(e.cond, s)) fire.push_back(&e);
  }
  for (const GEffect* e : fire) {
    for (int d : e->del) put(t, d, false);
  }
  for (const GEffect* e : fire) {
    for (int x : e->add) put(t, x, true);
    for (int x : e->nondet) forks.push_back(x);
  }
  if (forks.empty()) {
    out.push_back(std::move(t));
    return 1;
  }
  std::sort(forks.begin(), forks.end());
  forks.erase(std::unique(forks.begin(), forks.end()), forks.end());
  const std::size_t n = std::size_t{1} << std::min<std::size_t>(forks.size(), 20);
  for (std::size_t k = 0; k < n; ++k) {
    Bits f = t;
    for (std::size_t j = 0; j < forks.size() && j < 20; ++j) put(f, forks[j], (k >> j) & 1u);
    out.push_back(std::move(f));
  }
  return n;
}

struct Run {
  Bits bits;
  int world = 0;
  int cls = 0;  // observation class: runs with equal classes made the same observations
};

class Runner {
 public:
  Runner(const Impl& m, const Plan& plan, const WorldLimits& limits) : m_(m), plan_(plan), limits_(limits), g_(m) {}

  WorldCheck run() {
    if (plan_.root < 0 || plan_.root >= static_cast<int>(plan_.nodes.size())) {
      fail(-1, "the plan is empty");
      return out_;
    }
    Bindings none;
    if (!m_.goal) throw ValidationError("problem " + m_.problem_name + " has no :goal");
    // Intern every atom before sizing states: init, goal, then the plan's nodes.
    InitSpec spec = readInit(m_, g_);
    goal_ = g_.formula(*m_.goal, none);
    std::vector<int> reach;
    std::vector<bool> seen(plan_.nodes.size(), false);
    std::vector<int> stack{plan_.root};
    while (!stack.empty()) {
      int i = stack.back();
      stack.pop_back();
      if (i < 0 || i >= static_cast<int>(plan_.nodes.size()) || seen[i]) continue;
      seen[i] = true;
      reach.push_back(i);
      const PlanNode& node = plan_.nodes[i];
      if (node.kind == PlanNode::Kind::kAction) stack.push_back(node.next);
      for (const auto& o : node.on) stack.push_back(o.second);
    }
    actions_.resize(plan_.nodes.size());
    branch_atom_.assign(plan_.nodes.size(), -1);
    compile_error_.resize(plan_.nodes.size());
    for (int i : reach) {
      const PlanNode& node = plan_.nodes[i];
      if (node.kind == PlanNode::Kind::kAction) {
        actions_[i] = g_.action(node.action + "(" + join(node.args) + ")", compile_error_[i]);
      } else if (node.kind == PlanNode::Kind::kBranch && !node.on_value) {
        std::string name;
        std::vector<std::string> args;
        if (!splitGroundName(node.branch, name, args)) {
          compile_error_[i] = "cannot read the branch formula '" + node.branch + "'";
          continue;
        }
        auto ar = m_.arity.find(name);
        if (ar == m_.arity.end() || ar->second != static_cast<int>(args.size())) {
          compile_error_[i] = "'" + node.branch + "' is not an atom of this problem";
          continue;
        }
        bool ok = true;
        for (const auto& a : args) ok = ok && m_.object_index.count(a);
        if (!ok) {
          compile_error_[i] = "'" + node.branch + "' names an object the problem does not have";
          continue;
        }
        branch_atom_[i] = g_.intern(name + "(" + join(args) + ")");
      }
    }
    const int words = (g_.numAtoms() + 63) / 64 + 1;
    InitialWorlds init = enumerate(spec, g_.numAtoms(), words, limits_.max_worlds, true);
    free_ = init.free;
    if (!init.consistent || (init.worlds.empty() && !init.too_many)) {
      fail(-1, "the :init allows no world (its oneof/or clauses contradict the facts)");
      return out_;
    }
    if (init.too_many) {
      out_.status = WorldCheck::Status::kTooManyWorlds;
      out_.worlds = limits_.max_worlds;
      out_.message = "the :init allows more than " + std::to_string(limits_.max_worlds) + " initial worlds";
      return out_;
    }
    out_.worlds = static_cast<std::int64_t>(init.worlds.size());
    initial_ = init.worlds;
    std::vector<Run> runs;
    runs.reserve(init.worlds.size());
    for (std::size_t w = 0; w < init.worlds.size(); ++w)
      runs.push_back({std::move(init.worlds[w]), static_cast<int>(w), 0});
    total_runs_ = static_cast<std::int64_t>(runs.size());
    visit(plan_.root, std::move(runs), 0);
    return out_;
  }

 private:
  const Impl& m_;
  const Plan& plan_;
  WorldLimits limits_;
  Grounder g_;
  GF goal_;
  std::vector<std::optional<GAction>> actions_;
  std::vector<int> branch_atom_;
  std::vector<std::string> compile_error_;
  std::vector<int> free_;
  std::vector<Bits> initial_;
  std::vector<std::string> path_;
  WorldCheck out_;
  int next_class_ = 1;
  std::int64_t total_runs_ = 0;

  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
    return s;
  }

  bool failed() const { return out_.status != WorldCheck::Status::kValid; }

  std::string describeWorld(int w) const {
    std::string s;
    int shown = 0, total = 0;
    for (int a : free_) {
      if (!test(initial_[w], a)) continue;
      ++total;
      if (shown < 12) {
        s += (shown ? ", " : "") + g_.atomName(a);
        ++shown;
      }
    }
    if (total > shown) s += ", ... (" + std::to_string(total) + " in all)";
    return "#" + std::to_string(w) + " (true initially: " + (s.empty() ? "none of the uncertain atoms" : s) + ")";
  }

  void fail(int node, std::string message, int world = -1) {
    if (failed()) return;
    out_.status = WorldCheck::Status::kInvalid;
    out_.node = node;
    out_.message = std::move(message);
    for (std::size_t i = 0; i < path_.size(); ++i) out_.path += (i ? " > " : "") + path_[i];
    if (out_.path.empty()) out_.path = node >= 0 ? "nodes[" + std::to_string(node) + "]" : "the plan";
    if (world >= 0) out_.world = describeWorld(world);
  }

  void visit(int i, std::vector<Run> runs, std::size_t depth) {
    if (failed() || runs.empty()) return;
    if (depth > plan_.nodes.size() + 1) {
      fail(i, "the plan has a cycle");
      return;
    }
    const PlanNode& node = plan_.nodes[i];
    if (node.kind == PlanNode::Kind::kDone) {
      path_.push_back("nodes[" + std::to_string(i) + "] done");
      for (const Run& r : runs) {
        if (!eval(goal_, r.bits)) {
          fail(i, "the goal does not hold: " + whyFalse(goal_, r.bits, g_), r.world);
          break;
        }
      }
      out_.runs += static_cast<std::int64_t>(runs.size());
      path_.pop_back();
      return;
    }
    if (node.kind == PlanNode::Kind::kAction) {
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.action + "(" + join(node.args) + ")");
      if (!actions_[i]) {
        fail(i, compile_error_[i]);
        return;
      }
      const GAction& a = *actions_[i];
      std::vector<Run> next;
      next.reserve(runs.size());
      for (Run& r : runs) {
        if (!eval(a.pre, r.bits)) {
          fail(i, "the precondition of " + a.name + " does not hold: " + whyFalse(a.pre, r.bits, g_), r.world);
          return;
        }
        apply(a, r, next);
        if (total_runs_ > limits_.max_worlds) {
          out_.status = WorldCheck::Status::kTooManyWorlds;
          out_.message = "non-deterministic effects fork more than " + std::to_string(limits_.max_worlds) + " runs";
          return;
        }
      }
      if (!a.observe.empty()) {
        std::map<std::pair<int, std::vector<bool>>, int> classes;
        for (Run& r : next) {
          std::vector<bool> seen;
          for (int o : a.observe) seen.push_back(test(r.bits, o));
          auto [it, fresh] = classes.emplace(std::make_pair(r.cls, std::move(seen)), next_class_);
          if (fresh) ++next_class_;
          r.cls = it->second;
        }
      }
      std::vector<Run>().swap(runs);  // only the runs below stay alive down a long plan
      visit(node.next, std::move(next), depth + 1);
      path_.pop_back();
      return;
    }
    // a branch
    if (node.on_value) {
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch);
      fail(i, "branches on the value of '" + node.branch + "': PDDL problems have no functions");
      return;
    }
    if (branch_atom_[i] < 0) {
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch);
      fail(i, compile_error_[i]);
      return;
    }
    const int p = branch_atom_[i];
    std::unordered_map<int, std::pair<bool, int>> by_class;  // class -> (value, world)
    for (const Run& r : runs) {
      bool v = test(r.bits, p);
      auto [it, fresh] = by_class.emplace(r.cls, std::make_pair(v, r.world));
      if (!fresh && it->second.first != v) {
        path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch);
        fail(i,
             "the branch on " + node.branch + " is not justified: worlds " + std::to_string(it->second.second) +
                 " and " + std::to_string(r.world) +
                 " made the same observations so far but differ on it (a sensing action is missing)",
             r.world);
        return;
      }
    }
    std::vector<Run> parts[2];
    for (Run& r : runs) {
      bool v = test(r.bits, p);
      parts[v ? 0 : 1].push_back(std::move(r));
    }
    std::vector<Run>().swap(runs);
    for (bool v : {true, false}) {
      std::vector<Run>& part = parts[v ? 0 : 1];
      if (part.empty()) continue;
      const char* label = v ? "true" : "false";
      int child = -1;
      for (const auto& o : node.on) {
        if (o.first == label) child = o.second;
      }
      path_.push_back("nodes[" + std::to_string(i) + "] " + node.branch + "=" + label);
      if (child < 0) {
        fail(i, std::string("no branch for outcome '") + label + "', which this world reaches", part.front().world);
        return;
      }
      visit(child, std::move(part), depth + 1);
      path_.pop_back();
      if (failed()) return;
    }
  }

  void apply(const GAction& a, const Run& r, std::vector<Run>& out) {
    std::vector<Bits> next;
    std::size_t n = successors(a, r.bits, next);
    total_runs_ += static_cast<std::int64_t>(n) - 1;
    if (total_runs_ > limits_.max_worlds) return;
    for (auto& b : next) out.push_back({std::move(b), r.world, r.cls});
  }
};

// --- planning over explicit belief states -----------------------------------------

// splitmix64's finaliser: every input bit affects every output bit.
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A belief: the states the agent cannot tell apart, sorted and distinct.
struct Belief {
  std::vector<Bits> states;
  std::size_t hash = 0;
  bool operator==(const Belief& o) const { return hash == o.hash && states == o.states; }
  void finish() {
    std::sort(states.begin(), states.end());
    states.erase(std::unique(states.begin(), states.end()), states.end());
    std::uint64_t h = mix(states.size());
    for (const auto& b : states) {
      for (std::uint64_t w : b) h = mix(h ^ mix(w));
    }
    hash = static_cast<std::size_t>(h);
  }
  std::size_t bytes() const { return states.size() * (states.empty() ? 0 : states[0].size() * 8 + 24) + 48; }
};
struct BeliefHash {
  std::size_t operator()(const Belief& b) const { return b.hash; }
};
struct BitsHash {
  std::size_t operator()(const Bits& b) const {
    std::uint64_t h = 0;
    for (std::uint64_t w : b) h = mix(h ^ mix(w));
    return static_cast<std::size_t>(h);
  }
};

// Replaces atoms whose value is the same in every reachable state (static and
// known initially) by constants, and folds.
GF simplify(const GF& f, const std::vector<std::int8_t>& fixed) {
  GF out;
  switch (f.op) {
    case GF::Op::kTrue:
    case GF::Op::kFalse: return f;
    case GF::Op::kAtom:
      if (fixed[f.atom] == 2) return f;
      out.op = fixed[f.atom] ? GF::Op::kTrue : GF::Op::kFalse;
      return out;
    case GF::Op::kNot: {
      GF k = simplify(f.kids[0], fixed);
      if (k.op == GF::Op::kTrue || k.op == GF::Op::kFalse) {
        out.op = k.op == GF::Op::kTrue ? GF::Op::kFalse : GF::Op::kTrue;
        return out;
      }
      out.op = GF::Op::kNot;
      out.kids.push_back(std::move(k));
      return out;
    }
    case GF::Op::kAnd:
    case GF::Op::kOr: {
      const bool conj = f.op == GF::Op::kAnd;
      out.op = f.op;
      for (const auto& k : f.kids) {
        GF x = simplify(k, fixed);
        if (x.op == (conj ? GF::Op::kTrue : GF::Op::kFalse)) continue;
        if (x.op == (conj ? GF::Op::kFalse : GF::Op::kTrue)) return x;
        out.kids.push_back(std::move(x));
      }
      if (out.kids.empty()) out.op = conj ? GF::Op::kTrue : GF::Op::kFalse;
      if (out.kids.size() == 1) return out.kids[0];
      return out;
    }
  }
  return f;
}

constexpr int kInf = 1 << 28;

// The delete-relaxation cost of a formula (negative literals are free).
int relaxedCost(const GF& f, const std::vector<int>& cost) {
  switch (f.op) {
    case GF::Op::kTrue:
    case GF::Op::kNot: return 0;
    case GF::Op::kFalse: return kInf;
    case GF::Op::kAtom: return cost[f.atom];
    case GF::Op::kAnd: {
      int sum = 0;
      for (const auto& k : f.kids) sum = std::min(kInf, sum + relaxedCost(k, cost));
      return sum;
    }
    case GF::Op::kOr: {
      int best = kInf;
      for (const auto& k : f.kids) best = std::min(best, relaxedCost(k, cost));
      return best;
    }
  }
  return kInf;
}

class BeliefSearch {
 public:
  BeliefSearch(const Impl& m, const SearchLimits& limits, const WorldLimits& wl, SearchStats& stats)
      : m_(m), limits_(limits), wl_(wl), stats_(stats), g_(m), start_(std::chrono::steady_clock::now()) {}

  PlanResult run() {
    PlanResult r;
    if (!m_.goal) throw ValidationError("problem " + m_.problem_name + " has no :goal");
    InitSpec spec = readInit(m_, g_);
    Bindings none;
    goal_ = g_.formula(*m_.goal, none);
    groundActions();
    const int n = g_.numAtoms();
    words_ = (n + 63) / 64 + 1;
    InitialWorlds init = enumerate(spec, n, words_, wl_.max_worlds, true);
    if (init.too_many) {
      throw UnsupportedError("planning over worlds: the :init allows more than " + std::to_string(wl_.max_worlds) +
                             " initial worlds");
    }
    // Atoms no action changes keep their initial value; where that value is
    // the same in every world, conditions on them fold away.
    std::vector<std::int8_t> fixed(static_cast<std::size_t>(n), 2);
    std::vector<bool> fluent(static_cast<std::size_t>(n), false);
    for (const auto& a : actions_) {
      for (const auto& e : a.effects) {
        for (int x : e.add) fluent[x] = true;
        for (int x : e.del) fluent[x] = true;
        for (int x : e.nondet) fluent[x] = true;
      }
    }
    for (int x = 0; x < n; ++x) {
      if (fluent[x] || init.worlds.empty()) continue;
      bool v = test(init.worlds[0], x), same = true;
      for (const auto& w : init.worlds) same = same && test(w, x) == v;
      if (same) fixed[x] = v ? 1 : 0;
    }
    std::vector<GAction> kept;
    for (auto& a : actions_) {
      a.pre = simplify(a.pre, fixed);
      if (a.pre.op == GF::Op::kFalse) continue;
      for (auto& e : a.effects) e.cond = simplify(e.cond, fixed);
      std::erase_if(a.effects, [](const GEffect& e) { return e.cond.op == GF::Op::kFalse; });
      std::erase_if(a.observe, [&](int o) { return fixed[o] != 2 && !fluent[o]; });
      if (a.effects.empty() && a.observe.empty()) continue;
      kept.push_back(std::move(a));
    }
    actions_ = std::move(kept);
    Belief b0;
    b0.states = std::move(init.worlds);
    b0.finish();
    if (b0.states.empty()) {
      r.status = PlanStatus::kUnsolvable;
      return r;
    }
    try {
      bool path_dependent = false;
      int root = solve(b0, 0, path_dependent);
      if (root >= 0) {
        r.status = PlanStatus::kSolved;
        r.plan = compact(root);
      } else {
        r.status = hit_depth_ ? PlanStatus::kLimit : PlanStatus::kUnsolvable;
        if (hit_depth_) r.stats.limit = "depth";
      }
    } catch (const detail::LimitReached& stop) {
      r.status = stop.status;
      r.stats.limit = stop.which;
    }
    return r;
  }

 private:
  const Impl& m_;
  const SearchLimits& limits_;
  WorldLimits wl_;
  SearchStats& stats_;
  Grounder g_;
  std::chrono::steady_clock::time_point start_;
  GF goal_;
  std::vector<GAction> actions_;
  int words_ = 1;
  Plan plan_;
  std::unordered_map<Belief, int, BeliefHash> memo_;             // solved: node; failed for good: -1
  std::unordered_multimap<std::size_t, const Belief*> on_path_;  // the beliefs on the current path, by hash
  std::unordered_map<Bits, int, BitsHash> h_cache_;
  std::size_t memo_bytes_ = 0;
  bool hit_depth_ = false;

  void groundActions() {
    const std::size_t kMaxGround = 200'000;
    for (const Schema& s : m_.schemas) {
      std::vector<std::vector<int>> domains;
      std::size_t count = 1;
      for (const auto& p : s.params) {
        domains.emplace_back();
        for (int o = 0; o < static_cast<int>(m_.objects.size()); ++o) {
          if (m_.isA(m_.objects[o].type, p.second)) domains.back().push_back(o);
        }
        count *= domains.back().size();
        if (count > kMaxGround) break;
      }
      if (actions_.size() + count > kMaxGround) {
        throw UnsupportedError("planning over worlds: more than " + std::to_string(kMaxGround) + " ground actions",
                               s.where);
      }
      std::vector<std::size_t> idx(domains.size(), 0);
      for (std::size_t c = 0; c < count; ++c) {
        std::size_t rest = c;
        std::string text = s.name + "(";
        for (std::size_t j = domains.size(); j-- > 0;) {
          idx[j] = rest % domains[j].size();
          rest /= domains[j].size();
        }
        for (std::size_t j = 0; j < domains.size(); ++j) text += (j ? ", " : "") + m_.objects[domains[j][idx[j]]].name;
        std::string error;
        auto a = g_.action(text + ")", error);
        if (a) actions_.push_back(std::move(*a));
      }
    }
  }

  void checkLimits() {
    ++stats_.expanded;
    stats_.peak_memory_bytes = std::max(stats_.peak_memory_bytes, memo_bytes_);
    if (stats_.expanded >= limits_.max_nodes) throw detail::LimitReached{PlanStatus::kLimit, "nodes"};
    if (memo_bytes_ > limits_.max_memory_bytes) throw detail::LimitReached{PlanStatus::kLimit, "memory"};
    if (limits_.cancel && limits_.cancel->load(std::memory_order_relaxed)) {
      throw detail::LimitReached{PlanStatus::kCancelled, "cancelled"};
    }
    if (limits_.timeout_ms > 0 &&
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count() >
            static_cast<double>(limits_.timeout_ms)) {
      throw detail::LimitReached{PlanStatus::kLimit, "time"};
    }
  }

  // The additive delete-relaxation estimate from one state (kInf: the goal
  // is unreachable from it even ignoring deletes, so it is a dead end).
  int hState(const Bits& s) {
    auto it = h_cache_.find(s);
    if (it != h_cache_.end()) return it->second;
    std::vector<int> cost(static_cast<std::size_t>(g_.numAtoms()), kInf);
    for (int x = 0; x < g_.numAtoms(); ++x) {
      if (test(s, x)) cost[x] = 0;
    }
    for (bool changed = true; changed;) {
      changed = false;
      for (const auto& a : actions_) {
        int pre = relaxedCost(a.pre, cost);
        if (pre >= kInf) continue;
        for (const auto& e : a.effects) {
          int c = std::min(kInf, pre + relaxedCost(e.cond, cost) + 1);
          if (c >= kInf) continue;
          for (int x : e.add) {
            if (c < cost[x]) cost[x] = c, changed = true;
          }
          for (int x : e.nondet) {
            if (c < cost[x]) cost[x] = c, changed = true;
          }
        }
      }
    }
    int h = relaxedCost(goal_, cost);
    if (h_cache_.size() > 1'000'000) h_cache_.clear();
    h_cache_.emplace(s, h);
    return h;
  }

  // The largest estimate over up to 16 of the belief's states.
  int hBelief(const Belief& b) {
    int h = 0;
    const std::size_t n = b.states.size(), step = std::max<std::size_t>(1, n / 16);
    for (std::size_t i = 0; i < n; i += step) h = std::max(h, hState(b.states[i]));
    if (n > 1) h = std::max(h, hState(b.states.back()));
    return h;
  }

  bool goalIn(const Belief& b) const {
    for (const auto& s : b.states) {
      if (!eval(goal_, s)) return false;
    }
    return true;
  }

  struct Option {
    int action;
    Belief next;  // before observation
    int score;
  };

  int solve(const Belief& b, int depth, bool& path_dependent) {
    path_dependent = false;
    if (goalIn(b)) return doneNode();
    auto it = memo_.find(b);
    if (it != memo_.end()) return it->second;
    for (auto [at, end] = on_path_.equal_range(b.hash); at != end; ++at) {
      if (*at->second == b) {
        path_dependent = true;
        return -1;
      }
    }
    if (depth >= limits_.max_depth) {
      hit_depth_ = true;
      path_dependent = true;
      return -1;
    }
    checkLimits();
    std::vector<Option> options;
    for (int i = 0; i < static_cast<int>(actions_.size()); ++i) {
      const GAction& a = actions_[i];
      bool ok = true;
      for (const auto& s : b.states) {
        if (!eval(a.pre, s)) {
          ok = false;
          break;
        }
      }
      if (!ok) continue;
      Option o{i, {}, 0};
      for (const auto& s : b.states) successors(a, s, o.next.states);
      if (static_cast<std::int64_t>(o.next.states.size()) > wl_.max_worlds) continue;
      o.next.finish();
      if (o.next == b && !splits(a, b)) continue;  // changes nothing, tells nothing
      o.score = hBelief(o.next);
      if (o.score >= kInf) continue;
      options.push_back(std::move(o));
    }
    std::stable_sort(options.begin(), options.end(),
                     [](const Option& x, const Option& y) { return x.score < y.score; });

    auto on_path = on_path_.emplace(b.hash, &b);
    bool below_path = false;
    int result = -1;
    for (const Option& o : options) {
      bool pd = false;
      int sub = observeThen(actions_[o.action], o.next, 0, depth + 1, pd);
      below_path |= pd;
      if (sub >= 0) {
        const GAction& a = actions_[o.action];
        result = plan_.addAction(a.schema, a.args, sub);
        break;
      }
    }
    on_path_.erase(on_path);
    if (result >= 0 || !below_path) {
      memo_.emplace(b, result);
      memo_bytes_ += b.bytes() + 32;
    }
    path_dependent = result < 0 && below_path;
    return result;
  }

  bool splits(const GAction& a, const Belief& b) const {
    for (int o : a.observe) {
      bool first = test(b.states[0], o);
      for (const auto& s : b.states) {
        if (test(s, o) != first) return true;
      }
    }
    return false;
  }

  // After an action observing a.observe[k..]: a branch on each observed atom
  // the belief is divided on, then the plan for each part.
  int observeThen(const GAction& a, const Belief& b, std::size_t k, int depth, bool& path_dependent) {
    if (k == a.observe.size()) return solve(b, depth, path_dependent);
    const int o = a.observe[k];
    Belief yes, no;
    for (const auto& s : b.states) (test(s, o) ? yes : no).states.push_back(s);
    if (yes.states.empty() || no.states.empty()) return observeThen(a, b, k + 1, depth, path_dependent);
    yes.finish();
    no.finish();
    bool pd1 = false, pd2 = false;
    int t = observeThen(a, yes, k + 1, depth, pd1);
    if (t < 0) {
      path_dependent = pd1;
      return -1;
    }
    int f = observeThen(a, no, k + 1, depth, pd2);
    if (f < 0) {
      path_dependent = pd2;
      return -1;
    }
    return plan_.addBranch(g_.atomName(o), false, {{"true", t}, {"false", f}});
  }

  int done_ = -1;
  int doneNode() {
    if (done_ < 0) done_ = plan_.addDone();
    return done_;
  }

  // The nodes reachable from `root`, renumbered.
  Plan compact(int root) const {
    Plan out;
    std::unordered_map<int, int> map;
    std::function<int(int)> copy = [&](int i) -> int {
      auto it = map.find(i);
      if (it != map.end()) return it->second;
      const PlanNode& n = plan_.nodes[i];
      int j = -1;
      if (n.kind == PlanNode::Kind::kDone) {
        j = out.addDone();
      } else if (n.kind == PlanNode::Kind::kAction) {
        j = out.addAction(n.action, n.args, copy(n.next));
      } else {
        std::vector<std::pair<std::string, int>> on;
        for (const auto& [label, child] : n.on) on.emplace_back(label, copy(child));
        j = out.addBranch(n.branch, n.on_value, std::move(on));
      }
      map[i] = j;
      return j;
    };
    out.root = copy(root);
    return out;
  }
};

std::unique_ptr<Impl> build(std::string_view domain_text, const std::string& domain_file,
                            std::optional<std::string_view> problem_text, const std::string& problem_file) {
  auto m = std::make_unique<Impl>();
  m->domain_top = detail::readSexps(domain_text, domain_file);
  if (problem_text) m->problem_top = detail::readSexps(*problem_text, problem_file);
  std::vector<const Sexp*> domains, problems;
  for (auto* top : {&m->domain_top, &m->problem_top}) {
    for (const Sexp& def : *top) {
      if (!def.headed("define") || def.kids.size() < 2 || !def.kids[1].list || def.kids[1].kids.size() != 2) {
        throw ParseError("expected '(define (domain|problem NAME) ...)', found " + describe(def), def.where);
      }
      const std::string what = def.kids[1].kids[0].atom;
      if (what == "domain") {
        domains.push_back(&def);
      } else if (what == "problem") {
        problems.push_back(&def);
      } else {
        throw ParseError("expected 'domain' or 'problem', found '" + what + "'", def.kids[1].where);
      }
    }
  }
  if (domains.size() != 1) throw ValidationError("expected one PDDL domain, found " + std::to_string(domains.size()));
  if (problems.size() != 1)
    throw ValidationError("expected one PDDL problem, found " + std::to_string(problems.size()));
  readDomain(*m, *domains[0]);
  readProblem(*m, *problems[0]);
  return m;
}

}  // namespace

std::string WorldCheck::str() const {
  std::string n = std::to_string(worlds) + " initial world" + (worlds == 1 ? "" : "s");
  switch (status) {
    case Status::kValid: return "valid in every world (" + n + ", " + std::to_string(runs) + " runs)";
    case Status::kTooManyWorlds: return "undecided: too many worlds: " + message;
    case Status::kInvalid: break;
  }
  return "invalid at " + path + ": " + message + (world.empty() ? "" : " [world " + world + "]");
}

WorldModel::WorldModel(std::unique_ptr<detail::WorldData> impl) : impl_(std::move(impl)) {}
WorldModel::WorldModel(WorldModel&&) noexcept = default;
WorldModel& WorldModel::operator=(WorldModel&&) noexcept = default;
WorldModel::~WorldModel() = default;

WorldModel WorldModel::fromPddl(std::string_view domain_text, const std::string& domain_file,
                                std::optional<std::string_view> problem_text, const std::string& problem_file) {
  return WorldModel(build(domain_text, domain_file, problem_text, problem_file));
}

WorldModel WorldModel::load(const std::string& domain_path, const std::optional<std::string>& problem_path) {
  std::string d = readTextFile(domain_path);
  if (!problem_path) return fromPddl(d, domain_path);
  std::string p = readTextFile(*problem_path);
  return fromPddl(d, domain_path, std::string_view(p), *problem_path);
}

std::int64_t WorldModel::countWorlds(std::int64_t max) const {
  Grounder g(*impl_);
  InitSpec spec = readInit(*impl_, g);
  InitialWorlds w = enumerate(spec, g.numAtoms(), 1, max, false);
  if (!w.consistent) return 0;
  return w.too_many ? -1 : w.count;
}

WorldCheck WorldModel::validate(const Plan& plan, const WorldLimits& limits) const {
  if (limits.max_worlds <= 0) throw ValidationError("max_worlds must be positive");
  return Runner(*impl_, plan, limits).run();
}

}  // namespace kvp::knowledge

namespace kvp::knowledge {

PlanResult WorldModel::plan(const SearchLimits& limits, const WorldLimits& world_limits) const {
  auto start = std::chrono::steady_clock::now();
  SearchStats stats;
  PlanResult r = BeliefSearch(*impl_, limits, world_limits, stats).run();
  stats.limit = r.stats.limit;
  r.stats = stats;
  r.stats.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return r;
}

WorldPlanner::WorldPlanner(std::shared_ptr<const WorldModel> model, WorldLimits limits)
    : model_(std::move(model)), limits_(limits) {}

PlanResult WorldPlanner::solve(const GroundTask&, const SearchLimits& limits) { return model_->plan(limits, limits_); }

}  // namespace kvp::knowledge
