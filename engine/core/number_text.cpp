#include "core/number_text.h"

#include <charconv>
#include <cmath>
#include <system_error>

namespace kvp {

namespace {

// At most this much of the offending text goes into a message.
std::string shown(std::string_view text) {
  return text.size() > 40 ? std::string(text.substr(0, 37)) + "..." : std::string(text);
}

}  // namespace

std::optional<std::int64_t> integerFromText(std::string_view text) {
  std::int64_t v = 0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (text.empty() || ec != std::errc() || ptr != last) return std::nullopt;
  return v;
}

std::optional<double> numberFromText(std::string_view text) {
  const char* first = text.data();
  const char* last = text.data() + text.size();
  // from_chars takes no '+'; a '+' followed by another sign is not a number.
  if (first != last && *first == '+' && last - first > 1 && first[1] != '-') ++first;
  double v = 0;
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (first == last || ec != std::errc() || ptr != last || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::int64_t parseInteger(std::string_view text, std::int64_t min, std::int64_t max, const std::string& what,
                          const Location& where) {
  // All digits (and signs) but no value: too many digits for 64 bits.
  const bool digits = text.find_first_of("0123456789") != std::string_view::npos &&
                      text.find_first_not_of("-0123456789") == std::string_view::npos;
  const std::optional<std::int64_t> v = integerFromText(text);
  if (!v && !digits) throw ParseError("expected " + what + ", found '" + shown(text) + "'", where);
  if (!v || *v < min || *v > max) {
    throw ParseError(
        what + " " + shown(text) + " is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]",
        where);
  }
  return *v;
}

}  // namespace kvp
