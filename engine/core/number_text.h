#pragma once
// Numbers written in user text (domain files, command-line options), read
// whole and range-checked: std::from_chars, never std::stoi / std::stod
// (which throw std::out_of_range or std::invalid_argument, and so turn bad
// input into an "internal error").

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "core/error.h"

namespace kvp {

// The whole of `text` as a decimal integer (an optional '-', then digits);
// nullopt if it is not one, has anything before or after it, or does not fit
// in 64 bits.
std::optional<std::int64_t> integerFromText(std::string_view text);
// The whole of `text` as a finite number (an optional sign, decimal or
// scientific notation); nullopt if it is not one, has anything before or
// after it, or is beyond double range.
std::optional<double> numberFromText(std::string_view text);

// integerFromText, in [min, max]. @throws kvp::ParseError at `where`:
// "expected <what>, found 'x'" or "<what> x is out of range [min, max]".
std::int64_t parseInteger(std::string_view text, std::int64_t min, std::int64_t max, const std::string& what,
                          const Location& where);

}  // namespace kvp
