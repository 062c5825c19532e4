#pragma once
// The PDDL front end: classical PDDL (STRIPS, typing, negative
// preconditions, equality, conditional effects, quantifiers, constants) and
// contingent PDDL (`unknown`, `oneof`, `or` in :init, `:observe`, and
// `(:sensor ...)`), translated to the knowledge level into the same
// Domain + Problem as the KVP notation. docs/pddl.md describes the mapping.
//
// Errors are kvp::ParseError, TypeError or UnsupportedError with
// file:line:column. PDDL names are case-insensitive and are lower-cased.

#include <optional>
#include <string>
#include <string_view>

#include "knowledge/domain.h"

namespace kvp::knowledge {

// True if `text` starts, after whitespace and ';' comments, with "(define".
bool looksLikePddl(std::string_view text);

// Reads one PDDL file: a (define (domain ...)) into `domain`, or a
// (define (problem ...)) for the PDDL domain already in `domain`, which is
// returned. A file may hold a domain followed by a problem.
std::optional<Problem> parsePddlInto(Domain& domain, std::string_view text, const std::string& file);

}  // namespace kvp::knowledge
