#pragma once
// S-expressions for the PDDL readers (pddl.cpp, the knowledge-level front
// end, and world.cpp, the world-level model). Atoms are lower-cased, since
// PDDL names are case-insensitive; every node keeps its file:line:column.

#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"

namespace kvp::knowledge::detail {

struct Sexp {
  bool list = false;
  std::string atom;  // lower-cased; a variable keeps its '?'
  std::vector<Sexp> kids;
  Location where;

  bool isAtom(const char* s) const { return !list && atom == s; }
  // A list whose first element is the atom `head`.
  bool headed(const char* head) const { return list && !kids.empty() && kids[0].isAtom(head); }
  std::string head() const { return list && !kids.empty() && !kids[0].list ? kids[0].atom : ""; }
};

// "'name'", "'()'", "'(head ...)'" or "a list", for error messages.
std::string describe(const Sexp& e);

bool isVariable(const Sexp& e);

// Reads every top-level expression of `text`; ';' starts a comment. Throws
// ParseError (unbalanced parentheses, a bare '?') naming `file`:line:column.
std::vector<Sexp> readSexps(std::string_view text, const std::string& file);

}  // namespace kvp::knowledge::detail
