#pragma once
// What every KVP fuzz target shares: the input as text, and the rule that a
// kvp::Error (a parse error, a validation error with its place) is the
// expected answer to bad input, while anything else — another exception, a
// crash, a sanitizer report, a hang — is a finding.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "core/error.h"

namespace kvp::fuzz {

inline std::string_view asText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// "domain\n%%\nproblem": the two texts of a domain-and-problem target (no
// separator: all of it is the domain).
inline std::pair<std::string_view, std::string_view> splitDomainProblem(std::string_view text) {
  constexpr std::string_view kSeparator = "\n%%\n";
  auto at = text.find(kSeparator);
  if (at == std::string_view::npos) return {text, {}};
  return {text.substr(0, at), text.substr(at + kSeparator.size())};
}

// Runs `read`; a kvp::Error is an answer, not a finding.
template <class Read>
int expectErrorsOnly(Read read) {
  try {
    read();
  } catch (const kvp::Error&) {
  }
  return 0;
}

}  // namespace kvp::fuzz
