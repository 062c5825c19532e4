#pragma once
// PDDL at the world level, inside the knowledge module (world.h is the
// public face): the lifted model read from the s-expressions, ground
// formulas and actions over bitset states, the initial worlds an :init
// allows, and the successors of an action. Shared by the exact check
// (world_check.cpp) and the belief-state planner (search/belief_search.cpp).
// A world is a set of true ground atoms; atoms are numbered by the
// WorldGrounder as it meets them.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "knowledge/sexp.h"

namespace kvp::knowledge::detail {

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

bool eval(const GF& f, const Bits& s);
// Three-valued: 0 false, 1 true, 2 not yet decided (an unassigned atom).
int eval3(const GF& f, const std::vector<std::int8_t>& v);
// Appends the atoms `f` mentions.
void atomsOf(const GF& f, std::vector<int>& out);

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

struct WorldSchema {
  std::string name;
  std::vector<std::pair<std::string, int>> params;  // variable (with '?'), type
  const Sexp* pre = nullptr;
  std::vector<const Sexp*> effects, observes;
  Location where;
};

struct WorldObject {
  std::string name;
  int type = 0;
};

struct WorldData {
  std::vector<Sexp> domain_top, problem_top;  // owned; the pointers below point into them
  std::vector<std::string> type_names{"object"};
  std::vector<int> type_parent{-1};
  std::unordered_map<std::string, int> type_index{{"object", 0}};
  std::vector<WorldObject> objects;
  std::unordered_map<std::string, int> object_index;
  std::unordered_map<std::string, int> arity;  // predicates
  std::vector<WorldSchema> schemas;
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

// The domain and problem texts read into the lifted model. Throws
// ParseError, TypeError or UnsupportedError with file:line:column.
std::unique_ptr<WorldData> readWorldData(std::string_view domain_text, const std::string& domain_file,
                                         std::optional<std::string_view> problem_text, const std::string& problem_file);

// (a b - t c) from position `from`: each name with its type (null: object).
std::vector<std::pair<const Sexp*, const Sexp*>> typedList(const Sexp& list, std::size_t from);

// --- grounding -------------------------------------------------------------------

using Bindings = std::vector<std::pair<std::string, int>>;  // variable -> object

// Grounds formulas, actions and atoms of one WorldData, numbering atoms as
// it meets them (one per check or search, which sizes its states after).
class WorldGrounder {
 public:
  explicit WorldGrounder(const WorldData& m) : m_(m) {}
  int numAtoms() const { return static_cast<int>(names_.size()); }
  const std::string& atomName(int a) const { return names_[a]; }
  int intern(const std::string& name);
  int object(const Sexp& e, const Bindings& b) const;
  int atom(const Sexp& e, const Bindings& b);
  GF formula(const Sexp& e, Bindings& b);

  // Binds the variables of (forall|exists (vars) body) to every combination
  // of objects of their types and calls `body` for each.
  template <class Body>
  void quantify(const Sexp& e, Bindings& b, Body body);
  void effect(const Sexp& e, Bindings& b, const GF& cond, GAction& out);
  void observe(const Sexp& e, Bindings& b, std::vector<int>& out);

  // The ground action a plan node names, or an error message in `error`.
  std::optional<GAction> action(const std::string& text, std::string& error);

 private:
  const WorldData& m_;
  std::unordered_map<std::string, int> index_;
  std::vector<std::string> names_;
};

// Why `f` is false in `s`: the first false literal of a conjunction.
std::string whyFalse(const GF& f, const Bits& s, const WorldGrounder& g);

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

InitSpec readInit(const WorldData& m, WorldGrounder& g);

// Every assignment to the free atoms that satisfies the constraints, by
// backtracking (a constraint is checked as soon as one of its atoms is set);
// at most `max` worlds (else too_many), kept when `store`.
InitialWorlds enumerate(const InitSpec& spec, int n, int words, std::int64_t max, bool store);

std::size_t successors(const GAction& a, const Bits& s, std::vector<Bits>& out);

}  // namespace kvp::knowledge::detail
