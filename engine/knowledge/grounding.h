#pragma once
// Internal to the knowledge module: what grounding shares with the rest of
// it (the index key of the model's maps, the relevance analysis).

#include <string>
#include <vector>

namespace kvp::knowledge {
struct GroundModel;
}

namespace kvp::knowledge::detail {

// Fills model.relevance, atom_relevance and fn_relevance (relevance.cpp).
void computeRelevance(GroundModel& model);
// Fills model.part_relevance, one per goal part (after goal_parts).
void computePartRelevance(GroundModel& model);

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
