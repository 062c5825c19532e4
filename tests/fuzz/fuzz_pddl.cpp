// PDDL (classical and contingent): a domain, then (after a line "%%") a
// problem for it.
#include "fuzz_target.h"
#include "knowledge/pddl.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // (a pair, not a structured binding: clang 14 cannot capture those)
  const auto texts = kvp::fuzz::splitDomainProblem(kvp::fuzz::asText(data, size));
  return kvp::fuzz::expectErrorsOnly([&] {
    kvp::knowledge::Domain domain;
    kvp::knowledge::parsePddlInto(domain, texts.first, "domain.pddl");
    if (!texts.second.empty()) kvp::knowledge::parsePddlInto(domain, texts.second, "problem.pddl");
  });
}
