#pragma once
// The original PKS XML format (docs/language.md, "PKS XML"): <pks> with a
// <domain> (symbols and actions) and at most one <problem>. The formula and
// effect text inside the elements is KVP notation, read by KvpParser where
// it stands in the file. Internal; parser.h is the front door.

#include <optional>
#include <string>
#include <string_view>

#include "knowledge/domain.h"

namespace kvp::knowledge::detail {

// Reads `text` into `domain`; returns the problem if the file holds one.
// Throws ParseError / TypeError / UnsupportedError with file:line:column.
std::optional<Problem> readPks(std::string_view text, const std::string& file, Domain& domain);

}  // namespace kvp::knowledge::detail
