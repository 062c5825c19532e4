// The KVP notation: a domain, then (after a line "%%") a problem for it.
#include "fuzz_target.h"
#include "knowledge/parser.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // (a pair, not a structured binding: clang 14 cannot capture those)
  const auto texts = kvp::fuzz::splitDomainProblem(kvp::fuzz::asText(data, size));
  return kvp::fuzz::expectErrorsOnly([&] {
    kvp::knowledge::Domain domain;
    kvp::knowledge::parseInto(domain, texts.first, "domain.kvp");
    if (!texts.second.empty()) kvp::knowledge::parseInto(domain, texts.second, "problem.kvp");
  });
}
