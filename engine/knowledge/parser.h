#pragma once
// Front ends: KVP notation (.kvp) and the original PKS XML format, both into
// one in-memory Domain + Problem. docs/language.md is the grammar.
//
// Every error is a kvp::ParseError or kvp::TypeError whose Location names
// file:line:column, what was found and what was expected.

#include <optional>
#include <string>
#include <string_view>

#include "knowledge/domain.h"

namespace kvp::knowledge {

// A domain with the constants of one problem appended, and that problem.
struct Task {
  Domain domain;
  Problem problem;
};

enum class Format { kKvp, kPks, kPddl };

// The format of `text`: PDDL if it starts with "(define" (after ';'
// comments), PKS XML if its first element is <pks> (after an optional XML
// declaration and comments), else KVP notation.
Format detectFormat(std::string_view text);

// Parses domain declarations (and at most one problem) from `text` into
// `domain`. Returns the problem if the text holds one.
std::optional<Problem> parseInto(Domain& domain, std::string_view text, const std::string& file);

// Reads the domain file and, if given, the problem file (either may be KVP
// notation, PKS XML or PDDL). Without a problem file, the domain file must hold a
// problem. Throws NotFoundError / IoError for unreadable files, ParseError /
// TypeError for bad content.
Task loadTask(const std::string& domain_path, const std::optional<std::string>& problem_path = std::nullopt);

// As loadTask, from texts already in memory; names are used in errors.
Task parseTask(std::string_view domain_text, const std::string& domain_name,
               std::optional<std::string_view> problem_text = std::nullopt, const std::string& problem_name = "");

// Reads a whole file; throws NotFoundError or IoError naming it.
std::string readTextFile(const std::string& path);

}  // namespace kvp::knowledge
