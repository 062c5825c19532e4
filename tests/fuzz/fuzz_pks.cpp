// PKS's XML format: a domain and at most one problem in one file.
#include "fuzz_target.h"
#include "knowledge/pks_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return kvp::fuzz::expectErrorsOnly([&] {
    kvp::knowledge::Domain domain;
    kvp::knowledge::detail::readPks(kvp::fuzz::asText(data, size), "domain.xml", domain);
  });
}
