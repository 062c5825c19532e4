#pragma once
// The deterministic fragment of a knowledge-level problem, as classical
// PDDL (STRIPS with typing, negative preconditions, equality, conditional
// effects and quantifiers), for classical planners (docs/pddl.md, "Out").
//
// What maps to what:
//   K(p) / K(!p)             -> p / (not p)        (the known world is the world)
//   K(f(x) = t)              -> (f x t)            (a function becomes a predicate with its value last)
//   add(Kf, p) / add(Kf, !p) -> p / (not p); del(Kf, p) -> (not p)
//   add(Kf, f(x) = t)        -> the old value's atom deleted, (f x t) added
//   extern(e(x))             -> (e x), static, true where the extern-table says so
//   Kw, Kv, Kx, LCW effects  -> dropped (sensing has no classical counterpart)
//   Kw(p), Kv(f) queries     -> true; !Kw(p), !Kv(f) -> true (the fragment assumes nothing is sensed)
//   initial Kf facts         -> :init; everything else (unknown, Kw, Kx) -> false (closed world)
// Each approximation made for this problem is listed in `notes` (and as
// comments at the top of the domain text).

#include <string>
#include <vector>

#include "knowledge/domain.h"

namespace kvp::knowledge {

struct PddlExport {
  std::string domain;   // "(define (domain NAME) ...)"
  std::string problem;  // "(define (problem NAME) (:domain NAME) ...)"
  std::vector<std::string> notes;
};

// Throws UnsupportedError (with the construct's location) for what has no
// classical form here: function terms inside atoms or extern arguments, and
// a domain that declares externs when the problem has no extern-table
// (ValidationError).
PddlExport exportPddl(const Domain& domain, const Problem& problem);

}  // namespace kvp::knowledge
