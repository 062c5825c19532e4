#pragma once
// Internal to the knowledge module: the index key that grounding and the
// task's lookups share.

#include <string>
#include <vector>

namespace kvp::knowledge::detail {

// The key of an atom, function instance or extern call in the model's
// indices: the symbol index, then the constant arguments, as raw bytes.
inline std::string groundKey(const std::vector<int>& v) {
  std::string k;
  k.reserve(v.size() * 4);
  for (int x : v) {
    k.append(reinterpret_cast<const char*>(&x), sizeof x);
  }
  return k;
}

}  // namespace kvp::knowledge::detail
