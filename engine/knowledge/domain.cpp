#include "knowledge/domain.h"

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

}  // namespace kvp::knowledge
