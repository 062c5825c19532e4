// Grounding at the world level (WorldGrounder), the initial worlds an :init
// allows, and action successors (world_ground.h).

#include <algorithm>
#include <functional>

#include "knowledge/validate.h"
#include "knowledge/world_ground.h"

namespace kvp::knowledge::detail {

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

// --- grounding -------------------------------------------------------------------

int WorldGrounder::intern(const std::string& name) {
  auto [it, fresh] = index_.emplace(name, static_cast<int>(names_.size()));
  if (fresh) names_.push_back(name);
  return it->second;
}

int WorldGrounder::object(const Sexp& e, const Bindings& b) const {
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

int WorldGrounder::atom(const Sexp& e, const Bindings& b) {
  if (!e.list || e.kids.empty() || e.kids[0].list) throw ParseError("expected an atom, found " + describe(e), e.where);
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

template <class Body>
void WorldGrounder::quantify(const Sexp& e, Bindings& b, Body body) {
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

GF WorldGrounder::formula(const Sexp& e, Bindings& b) {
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

void WorldGrounder::effect(const Sexp& e, Bindings& b, const GF& cond, GAction& out) {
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

void WorldGrounder::observe(const Sexp& e, Bindings& b, std::vector<int>& out) {
  if (e.headed("and")) {
    for (std::size_t i = 1; i < e.kids.size(); ++i) observe(e.kids[i], b, out);
  } else if (e.headed("not") && e.kids.size() == 2) {
    observe(e.kids[1], b, out);
  } else {
    out.push_back(atom(e, b));
  }
}

std::optional<GAction> WorldGrounder::action(const std::string& text, std::string& error) {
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
  const WorldSchema& s = m_.schemas[it->second];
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

std::string whyFalse(const GF& f, const Bits& s, const WorldGrounder& g) {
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

InitSpec readInit(const WorldData& m, WorldGrounder& g) {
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

// --- successors ------------------------------------------------------------------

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

}  // namespace kvp::knowledge::detail
