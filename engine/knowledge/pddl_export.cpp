#include "knowledge/pddl_export.h"

#include <set>
#include <sstream>

namespace kvp::knowledge {

namespace {

class Exporter {
 public:
  Exporter(const Domain& d, const Problem& p) : d_(d), p_(p) {}

  PddlExport run() {
    if (!d_.externs.empty() && !p_.has_extern_table) {
      throw ValidationError("the domain declares extern '" + d_.externs[0].name +
                                "' but the problem has no 'extern-table:' to export it from",
                            p_.where);
    }
    std::ostringstream actions;
    for (const auto& a : d_.actions) action(a, actions);
    PddlExport out;
    std::ostringstream dom;
    dom << "; The deterministic fragment of knowledge-level domain " << d_.name << ", written by kvp export --pddl.\n";
    for (const auto& n : notes_) dom << "; " << n << "\n";
    dom << "(define (domain " << d_.name << ")\n";
    dom << "  (:requirements :strips :typing :negative-preconditions :equality :conditional-effects "
           ":universal-preconditions :existential-preconditions)\n";
    if (d_.types.size() > 1) {
      dom << "  (:types";
      for (std::size_t t = 1; t < d_.types.size(); ++t)
        dom << " " << d_.types[t].name << " - " << typeName(d_.types[t].parent);
      dom << ")\n";
    }
    if (!used_constants_.empty()) {
      dom << "  (:constants";
      for (int c : used_constants_) dom << " " << d_.constants[c].name << " - " << typeName(d_.constants[c].type);
      dom << ")\n";
    }
    dom << "  (:predicates";
    for (const auto& pr : d_.predicates) {
      dom << " (" << pr.name;
      for (std::size_t i = 0; i < pr.arg_types.size(); ++i) dom << " ?a" << i << " - " << typeName(pr.arg_types[i]);
      dom << ")";
    }
    for (const auto& f : d_.functions) {
      dom << " (" << f.name;
      for (std::size_t i = 0; i < f.arg_types.size(); ++i) dom << " ?a" << i << " - " << typeName(f.arg_types[i]);
      dom << " ?value - " << typeName(f.value_type) << ")";
    }
    for (const auto& e : d_.externs) {
      dom << " (" << e.name;
      for (std::size_t i = 0; i < e.arg_types.size(); ++i) dom << " ?a" << i << " - " << typeName(e.arg_types[i]);
      dom << ")";
    }
    dom << ")\n" << actions.str() << ")\n";
    out.domain = dom.str();

    std::ostringstream prob;
    prob << "(define (problem " << (p_.name.empty() ? "problem" : p_.name) << ") (:domain " << d_.name << ")\n";
    prob << "  (:objects";
    for (int c = 0; c < static_cast<int>(d_.constants.size()); ++c) {
      if (!used_constants_.count(c))
        prob << "\n    " << d_.constants[c].name << " - " << typeName(d_.constants[c].type);
    }
    prob << ")\n  (:init";
    std::vector<std::string> no_slots;
    for (const auto& e : p_.init) initFact(e, prob);
    for (const auto& f : p_.extern_table) {
      prob << "\n    (" << d_.externs[f.extern_id].name;
      for (int c : f.args) prob << " " << d_.constants[c].name;
      prob << ")";
    }
    prob << ")\n";
    const Formula* goal = p_.goal ? &*p_.goal : d_.goal ? &*d_.goal : nullptr;
    if (!goal) throw ValidationError("problem " + p_.name + " has no goal (and its domain none)", p_.where);
    names_.assign(static_cast<std::size_t>(std::max(p_.goal ? p_.goal_slots : d_.goal_slots, 0)) + 64, "");
    for (std::size_t i = 0; i < names_.size(); ++i) names_[i] = "?q" + std::to_string(i);
    in_problem_ = true;
    prob << "  (:goal " << formula(*goal) << "))\n";
    out.problem = prob.str();
    out.notes.assign(notes_.begin(), notes_.end());
    return out;
  }

 private:
  const Domain& d_;
  const Problem& p_;
  std::vector<std::string> names_;  // slot -> "?name"
  std::set<int> used_constants_;
  std::set<std::string> notes_;
  bool in_problem_ = false;
  int fresh_ = 0;

  std::string typeName(int t) const { return t <= 0 ? "object" : d_.types[t].name; }

  void note(const std::string& n) { notes_.insert(n); }

  std::string term(const Term& t) {
    switch (t.kind) {
      case Term::Kind::kVariable:
        return t.id >= 0 && t.id < static_cast<int>(names_.size()) ? names_[t.id] : "?q" + std::to_string(t.id);
      case Term::Kind::kConstant:
        if (!in_problem_) used_constants_.insert(t.id);
        return d_.constants[t.id].name;
      case Term::Kind::kFunction: break;
    }
    throw UnsupportedError("a function term inside an atom or an extern call has no classical form here", t.where);
  }

  std::string atom(const Atom& a) {
    std::string s = "(" + d_.predicates[a.predicate].name;
    for (const auto& t : a.args) s += " " + term(t);
    return s + ")";
  }

  // (f args value) for a function term and a value term.
  std::string fnAtom(const Term& f, const std::string& value) {
    std::string s = "(" + d_.functions[f.id].name;
    for (const auto& t : f.args) s += " " + term(t);
    return s + " " + value + ")";
  }

  std::string formula(const Formula& f) {
    using Op = Formula::Op;
    switch (f.op) {
      case Op::kTrue: return "(and)";
      case Op::kKnowAtom: return f.negative ? "(not " + atom(f.atom) + ")" : atom(f.atom);
      case Op::kKnowEqual: {
        std::string s = equality(f.lhs, f.rhs);
        return f.negative ? "(not " + s + ")" : s;
      }
      case Op::kKnowWhether:
      case Op::kKnowValue:
        note("Kw/Kv queries are taken as true: the deterministic fragment assumes nothing needs sensing");
        return "(and)";
      case Op::kExtern: {
        std::string s = "(" + d_.externs[f.extern_id].name;
        for (const auto& t : f.extern_args) s += " " + term(t);
        return s + ")";
      }
      case Op::kNot: {
        const Formula& k = f.kids[0];
        if (k.op == Op::kKnowWhether || k.op == Op::kKnowValue) {
          note("Kw/Kv queries are taken as true: the deterministic fragment assumes nothing needs sensing");
          return "(and)";
        }
        if (k.op == Op::kTrue) return "(or)";
        note("'not known' (!K) queries become negations: the known world is taken as the world");
        return "(not " + formula(k) + ")";
      }
      case Op::kAnd:
      case Op::kOr: {
        std::string s = f.op == Op::kAnd ? "(and" : "(or";
        for (const auto& k : f.kids) s += " " + formula(k);
        return s + ")";
      }
      case Op::kForall:
      case Op::kExists: {
        std::string v = bind(f.var);
        return std::string(f.op == Op::kForall ? "(forall (" : "(exists (") + v + " - " + typeName(f.var_type) + ") " +
               formula(f.kids[0]) + ")";
      }
    }
    return "(and)";
  }

  std::string bind(int slot) {
    if (slot >= static_cast<int>(names_.size())) names_.resize(static_cast<std::size_t>(slot) + 1);
    names_[slot] = "?q" + std::to_string(slot);
    return names_[slot];
  }

  // K(t1 = t2): function sides become their predicate with a fresh value variable.
  std::string equality(const Term& a, const Term& b) {
    const bool fa = a.kind == Term::Kind::kFunction, fb = b.kind == Term::Kind::kFunction;
    if (!fa && !fb) return "(= " + term(a) + " " + term(b) + ")";
    if (fa && !fb) return fnAtom(a, term(b));
    if (!fa && fb) return fnAtom(b, term(a));
    std::string v = "?fv" + std::to_string(fresh_++);
    return "(exists (" + v + " - " + typeName(d_.functions[a.id].value_type) + ") (and " + fnAtom(a, v) + " " +
           fnAtom(b, v) + "))";
  }

  // Effects as PDDL effect text; empty when nothing deterministic remains.
  std::string effect(const Effect& e) {
    using Kind = Effect::Kind;
    switch (e.kind) {
      case Kind::kAtom:
        if (e.db != Database::kKf) {
          if (e.db == Database::kKw) note("Kw effects (sensing) are dropped");
          if (e.db == Database::kLcw) note("LCW effects are dropped (the classical world is closed)");
          return "";
        }
        if (e.add) return e.negative ? "(not " + atom(e.atom) + ")" : atom(e.atom);
        if (e.negative) {
          note("del(Kf, !p) (forgetting that p is false) is dropped");
          return "";
        }
        return "(not " + atom(e.atom) + ")";
      case Kind::kAssign: {
        if (!e.add) return "(not " + fnAtom(e.lhs, term(e.rhs)) + ")";
        std::string old = "?old" + std::to_string(fresh_++);
        return "(forall (" + old + " - " + typeName(d_.functions[e.lhs.id].value_type) + ") (when " +
               fnAtom(e.lhs, old) + " (not " + fnAtom(e.lhs, old) + "))) " + fnAtom(e.lhs, term(e.rhs));
      }
      case Kind::kValue: note("Kv effects (sensing) are dropped"); return "";
      case Kind::kXor: note("Kx effects are dropped"); return "";
      case Kind::kWhen: {
        std::string body = effects(e.body);
        if (body.empty()) return "";
        return "(when " + formula(e.condition) + " " + body + ")";
      }
      case Kind::kForall: {
        std::string v = bind(e.var);
        std::string body = effects(e.body);
        if (body.empty()) return "";
        return "(forall (" + v + " - " + typeName(e.var_type) + ") " + body + ")";
      }
    }
    return "";
  }

  std::string effects(const std::vector<Effect>& list) {
    std::vector<std::string> parts;
    for (const auto& e : list) {
      std::string s = effect(e);
      if (!s.empty()) parts.push_back(std::move(s));
    }
    if (parts.empty()) return "";
    if (parts.size() == 1 && parts[0].find(") (") == std::string::npos) return parts[0];
    std::string s = "(and";
    for (const auto& p : parts) s += " " + p;
    return s + ")";
  }

  void action(const ActionDecl& a, std::ostringstream& out) {
    names_.assign(static_cast<std::size_t>(std::max(a.slots, static_cast<int>(a.params.size()))), "");
    for (std::size_t i = 0; i < names_.size(); ++i) names_[i] = "?q" + std::to_string(i);
    for (std::size_t i = 0; i < a.params.size(); ++i) names_[i] = "?" + a.params[i].name;
    std::string eff = effects(a.effects);
    if (eff.empty()) {
      note("action " + a.name + " only senses: left out");
      return;
    }
    out << "  (:action " << a.name << "\n    :parameters (";
    for (std::size_t i = 0; i < a.params.size(); ++i) {
      out << (i ? " " : "") << "?" << a.params[i].name << " - " << typeName(a.params[i].type);
    }
    out << ")\n    :precondition " << formula(a.precondition) << "\n    :effect " << eff << ")\n";
  }

  void initFact(const Effect& e, std::ostringstream& out) {
    in_problem_ = true;
    if (e.kind == Effect::Kind::kAtom && e.db == Database::kKf && e.add && !e.negative) {
      out << "\n    " << atom(e.atom);
    } else if (e.kind == Effect::Kind::kAssign && e.add) {
      out << "\n    " << fnAtom(e.lhs, term(e.rhs));
    } else if (e.kind == Effect::Kind::kAtom && e.db == Database::kKw) {
      note("initial Kw knowledge is dropped: those atoms are false in the exported problem");
    } else if (e.kind == Effect::Kind::kXor) {
      note("initial Kx (oneof) knowledge is dropped: its atoms are false in the exported problem");
    } else if (e.kind == Effect::Kind::kValue) {
      note("initial Kv knowledge is dropped");
    }
    in_problem_ = false;
  }
};

}  // namespace

PddlExport exportPddl(const Domain& domain, const Problem& problem) { return Exporter(domain, problem).run(); }

}  // namespace kvp::knowledge
