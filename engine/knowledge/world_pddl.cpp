// The world model's PDDL reader: (define (domain ...)) and (define (problem
// ...)) into the lifted WorldData (types, objects, predicates, action
// schemas, the :init items and the goal), read apart from the
// knowledge-level translation of pddl.cpp.

#include <functional>

#include "knowledge/world_ground.h"

namespace kvp::knowledge::detail {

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

namespace {

int typeRef(WorldData& m, const Sexp* t, bool declare) {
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

void addObjects(WorldData& m, const Sexp& sec) {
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

void readDomain(WorldData& m, const Sexp& def) {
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
    WorldSchema s;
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

void readProblem(WorldData& m, const Sexp& def) {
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

}  // namespace

std::unique_ptr<WorldData> readWorldData(std::string_view domain_text, const std::string& domain_file,
                                         std::optional<std::string_view> problem_text,
                                         const std::string& problem_file) {
  auto m = std::make_unique<WorldData>();
  m->domain_top = readSexps(domain_text, domain_file);
  if (problem_text) m->problem_top = readSexps(*problem_text, problem_file);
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

}  // namespace kvp::knowledge::detail
