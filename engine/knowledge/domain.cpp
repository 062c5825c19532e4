#include "knowledge/domain.h"

#include <algorithm>

namespace kvp::knowledge {

const char* toString(Database db) {
  switch (db) {
    case Database::kKf: return "Kf";
    case Database::kKw: return "Kw";
    case Database::kKv: return "Kv";
    case Database::kKx: return "Kx";
    case Database::kLcw: return "LCW";
  }
  return "?";
}

Domain::Domain() { addType({"any", -1, {}}); }

namespace {
template <class Decl>
int addNamed(std::vector<Decl>& table, std::unordered_map<std::string, int>& index, Decl decl, const char* what) {
  auto it = index.find(decl.name);
  if (it != index.end()) {
    const Location& first = table[it->second].where;
    std::string there = first.empty() ? "" : " (first defined at " + first.str() + ")";
    throw TypeError(std::string("duplicate definition of ") + what + " '" + decl.name + "'" + there, decl.where);
  }
  int id = static_cast<int>(table.size());
  index.emplace(decl.name, id);
  table.push_back(std::move(decl));
  return id;
}
}  // namespace

int Domain::addType(TypeDecl t) { return addNamed(types, type_index_, std::move(t), "type"); }
int Domain::addConstant(ConstantDecl c) { return addNamed(constants, constant_index_, std::move(c), "constant"); }
int Domain::addPredicate(PredicateDecl p) { return addNamed(predicates, predicate_index_, std::move(p), "predicate"); }
int Domain::addFunction(FunctionDecl f) { return addNamed(functions, function_index_, std::move(f), "function"); }
int Domain::addExtern(ExternDecl e) { return addNamed(externs, extern_index_, std::move(e), "extern"); }
int Domain::addAction(ActionDecl a) { return addNamed(actions, action_index_, std::move(a), "action"); }

bool Domain::isSubtype(int sub, int super) const {
  for (int t = sub; t >= 0; t = types[t].parent) {
    if (t == super) return true;
  }
  return false;
}

std::vector<int> Domain::constantsOf(int type) const {
  std::vector<int> out;
  for (int c = 0; c < static_cast<int>(constants.size()); ++c) {
    if (isSubtype(constants[c].type, type)) out.push_back(c);
  }
  return out;
}

std::string termToString(const Domain& d, const Term& t, const std::vector<std::string>* slot_names) {
  switch (t.kind) {
    case Term::Kind::kVariable:
      if (slot_names && t.id < static_cast<int>(slot_names->size())) return "?" + (*slot_names)[t.id];
      return "?" + std::to_string(t.id);
    case Term::Kind::kConstant: return d.constants[t.id].name;
    case Term::Kind::kFunction: {
      std::string s = d.functions[t.id].name + "(";
      for (std::size_t i = 0; i < t.args.size(); ++i) s += (i ? ", " : "") + termToString(d, t.args[i], slot_names);
      return s + ")";
    }
  }
  return "?";
}

std::string atomToString(const Domain& d, const Atom& a, const std::vector<std::string>* slot_names) {
  std::string s = d.predicates[a.predicate].name + "(";
  for (std::size_t i = 0; i < a.args.size(); ++i) s += (i ? ", " : "") + termToString(d, a.args[i], slot_names);
  return s + ")";
}

namespace {

int largestSlot(const Term& t) {
  int m = t.kind == Term::Kind::kVariable ? t.id : -1;
  for (const auto& a : t.args) m = std::max(m, largestSlot(a));
  return m;
}

int largestSlot(const Formula& f) {
  int m = std::max({f.var, largestSlot(f.lhs), largestSlot(f.rhs)});
  for (const auto& a : f.atom.args) m = std::max(m, largestSlot(a));
  for (const auto& a : f.extern_args) m = std::max(m, largestSlot(a));
  for (const auto& k : f.kids) m = std::max(m, largestSlot(k));
  return m;
}

std::string formulaText(const Domain& d, const Formula& f, const std::vector<std::string>& names) {
  using Op = Formula::Op;
  auto terms = [&](const std::vector<Term>& args) {
    std::string s;
    for (std::size_t i = 0; i < args.size(); ++i) s += (i ? ", " : "") + termToString(d, args[i], &names);
    return s;
  };
  auto part = [&](const Formula& k) {
    std::string s = formulaText(d, k, names);
    return k.op == Op::kAnd || k.op == Op::kOr ? "(" + s + ")" : s;
  };
  switch (f.op) {
    case Op::kTrue: return "true";
    case Op::kKnowAtom: return std::string("K(") + (f.negative ? "!" : "") + atomToString(d, f.atom, &names) + ")";
    case Op::kKnowEqual:
      return "K(" + termToString(d, f.lhs, &names) + (f.negative ? " != " : " = ") + termToString(d, f.rhs, &names) +
             ")";
    case Op::kKnowWhether: return "Kw(" + atomToString(d, f.atom, &names) + ")";
    case Op::kKnowValue: return "Kv(" + termToString(d, f.lhs, &names) + ")";
    case Op::kExtern: {
      const std::string& name = d.externs[static_cast<std::size_t>(f.extern_id)].name;
      return "extern(" + name + (f.extern_args.empty() ? "" : "(" + terms(f.extern_args) + ")") + ")";
    }
    case Op::kNot: return "!" + part(f.kids[0]);
    case Op::kAnd:
    case Op::kOr: {
      std::string s;
      for (std::size_t i = 0; i < f.kids.size(); ++i)
        s += (i ? (f.op == Op::kAnd ? " & " : " | ") : "") + part(f.kids[i]);
      return f.kids.empty() ? (f.op == Op::kAnd ? "true" : "!true") : s;
    }
    case Op::kForall:
    case Op::kExists:
      return std::string(f.op == Op::kForall ? "forallK(?" : "existsK(?") + names[static_cast<std::size_t>(f.var)] +
             ":" + d.types[static_cast<std::size_t>(f.var_type)].name + ") " + part(f.kids[0]);
  }
  return "true";
}

}  // namespace

std::string formulaToString(const Domain& d, const Formula& f) {
  std::vector<std::string> names;
  for (int i = 0; i <= largestSlot(f); ++i) names.push_back("v" + std::to_string(i));
  return formulaText(d, f, names);
}

}  // namespace kvp::knowledge
