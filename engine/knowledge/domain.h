#pragma once
// The lifted, in-memory form of a planning domain and problem, shared by both
// front ends (KVP notation, PKS XML) and, later, PDDL. Symbols are interned
// into tables; formulas and effects refer to them by index. Variables are
// indices into a binding frame (action parameters first, then quantified
// variables), so grounding is substitution by array.

#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/error.h"

namespace kvp::knowledge {

// --- symbols ---------------------------------------------------------------

struct TypeDecl {
  std::string name;
  int parent = -1;  // index of the supertype, -1 for a root type
  Location where;
};

struct ConstantDecl {
  std::string name;
  int type = 0;
  Location where;
};

struct PredicateDecl {
  std::string name;
  std::vector<int> arg_types;
  Location where;
};

struct FunctionDecl {
  std::string name;
  std::vector<int> arg_types;
  int value_type = 0;
  Location where;
};

struct ExternDecl {
  std::string name;
  std::vector<int> arg_types;
  bool cached = true;
  Location where;
};

// --- terms and formulas ----------------------------------------------------

struct Term {
  enum class Kind { kVariable, kConstant, kFunction };
  Kind kind = Kind::kConstant;
  int id = 0;              // variable slot, constant index or function index
  std::vector<Term> args;  // function arguments (variables or constants)
  Location where;

  static Term variable(int slot, Location at = {}) { return {Kind::kVariable, slot, {}, std::move(at)}; }
  static Term constant(int c, Location at = {}) { return {Kind::kConstant, c, {}, std::move(at)}; }
};

struct Atom {
  int predicate = 0;
  std::vector<Term> args;
  Location where;
};

// A knowledge-level query (precondition or goal).
struct Formula {
  enum class Op {
    kTrue,
    kKnowAtom,     // K(p) or, with `negative`, K(!p)
    kKnowEqual,    // K(t1 = t2) or, with `negative`, K(t1 != t2)
    kKnowWhether,  // Kw(p)
    kKnowValue,    // Kv(t)
    kExtern,       // extern(name(args)): true when the procedure answers true
    kNot,          // !query (negation of a knowledge query: "not known")
    kAnd,
    kOr,
    kForall,  // forallK(?x:type) body — over the problem's constants
    kExists,  // existsK(?x:type) body
  };
  Op op = Op::kTrue;
  bool negative = false;
  Atom atom;           // kKnowAtom, kKnowWhether
  Term lhs, rhs;       // kKnowEqual; lhs is the term of kKnowValue
  int extern_id = -1;  // kExtern
  std::vector<Term> extern_args;
  std::vector<Formula> kids;    // kNot (one), kAnd, kOr, kForall/kExists (one: the body)
  int var = -1, var_type = -1;  // kForall, kExists: the bound slot and its type
  Location where;
};

enum class Database { kKf, kKw, kKv, kKx, kLcw };
const char* toString(Database db);

struct Effect {
  enum class Kind {
    kAtom,    // add/del(D, p) or (D = Kf) add/del(Kf, !p); D in Kf, Kw, LCW
    kAssign,  // add(Kf, f(args) = t) / del(Kf, f(args) = t)
    kValue,   // add/del(Kv, f(args))
    kXor,     // add(Kx, l1 | l2 | ...)
    kWhen,    // cond => effects
    kForall,  // forallK(?x:type) effects (each usually a kWhen)
  };
  Kind kind = Kind::kAtom;
  bool add = true;
  Database db = Database::kKf;
  bool negative = false;                        // kAtom in Kf: the literal !p
  Atom atom;                                    // kAtom
  Term lhs, rhs;                                // kAssign: lhs = f(args), rhs = value term; kValue: lhs
  std::vector<std::pair<Atom, bool>> literals;  // kXor: (atom, negative)
  bool exclusive = true;                        // kXor: false for an at-least-one clause (PDDL `or` in :init)
  Formula condition;                            // kWhen
  std::vector<Effect> body;                     // kWhen, kForall
  int var = -1, var_type = -1;                  // kForall
  Location where;
};

struct Parameter {
  std::string name;  // without '?'
  int type = 0;
  Location where;
};

struct ActionDecl {
  std::string name;
  std::vector<Parameter> params;  // slots 0 .. params.size()-1
  int slots = 0;                  // params plus every quantified variable
  Formula precondition;
  std::vector<Effect> effects;
  Location where;
};

struct Problem {
  std::string name;
  std::string domain;
  // Initial knowledge as add effects: add(Kf, p), add(Kf, !p),
  // add(Kf, f(c) = v), add(Kw, p), add(Kv, f(c)), add(Kx, l1 | l2), add(LCW, p(?x, c)).
  std::vector<Effect> init;
  int init_slots = 0;  // wildcard slots of LCW patterns
  // A table of extern answers for planning without geometry: the listed
  // ground calls answer true, every other call of a tabled extern false.
  struct ExternFact {
    int extern_id;
    std::vector<int> args;  // constants
    Location where;
  };
  std::vector<ExternFact> extern_table;
  bool has_extern_table = false;  // an `extern-table:` section was given (it may be empty)
  std::optional<Formula> goal;
  int goal_slots = 0;
  Location where;
  // What a front end approximated or left out for this problem (PDDL: dropped
  // `or` clauses in :init, ignored action costs, ...); empty for KVP notation.
  std::vector<std::string> notes;
};

// A domain together with the constants of one problem. Constants declared in
// the domain come first; a problem's objects are appended by the front end.
class Domain {
 public:
  std::string name;
  Location where;

  std::vector<TypeDecl> types;  // types[0] is "any", the implicit root of every type
  std::vector<ConstantDecl> constants;
  std::vector<PredicateDecl> predicates;
  std::vector<FunctionDecl> functions;
  std::vector<ExternDecl> externs;
  std::vector<ActionDecl> actions;
  std::optional<Formula> goal;  // a domain-level default goal (Table I style)
  int goal_slots = 0;
  std::vector<std::string> notes;  // what a front end approximated in the domain (copied to problems)

  Domain();

  // Lookups by name; -1 when absent.
  int findType(const std::string& n) const { return find(type_index_, n); }
  int findConstant(const std::string& n) const { return find(constant_index_, n); }
  int findPredicate(const std::string& n) const { return find(predicate_index_, n); }
  int findFunction(const std::string& n) const { return find(function_index_, n); }
  int findExtern(const std::string& n) const { return find(extern_index_, n); }
  int findAction(const std::string& n) const { return find(action_index_, n); }

  // Adders; each throws TypeError on a duplicate name, naming both places.
  int addType(TypeDecl t);
  int addConstant(ConstantDecl c);
  int addPredicate(PredicateDecl p);
  int addFunction(FunctionDecl f);
  int addExtern(ExternDecl e);
  int addAction(ActionDecl a);

  // True if `sub` is `super` or one of its descendants.
  bool isSubtype(int sub, int super) const;
  // True if one of the two types is a subtype of the other.
  bool typesRelated(int a, int b) const { return isSubtype(a, b) || isSubtype(b, a); }
  // The constants whose type is `type` or one of its subtypes, in declaration order.
  std::vector<int> constantsOf(int type) const;

 private:
  static int find(const std::unordered_map<std::string, int>& m, const std::string& n) {
    auto it = m.find(n);
    return it == m.end() ? -1 : it->second;
  }
  std::unordered_map<std::string, int> type_index_, constant_index_, predicate_index_, function_index_, extern_index_,
      action_index_;
};

// Human-readable forms, used by plan output and error messages.
std::string termToString(const Domain& d, const Term& t, const std::vector<std::string>* slot_names = nullptr);
std::string atomToString(const Domain& d, const Atom& a, const std::vector<std::string>* slot_names = nullptr);
// A query in KVP notation that the parser reads back to the same formula
// (variables are named ?v<slot>; compound parts are parenthesised).
std::string formulaToString(const Domain& d, const Formula& f);

}  // namespace kvp::knowledge
