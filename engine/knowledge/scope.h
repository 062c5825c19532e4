#pragma once
// The variables visible at one point of a domain text (action parameters
// and quantified variables) and the slots they occupy; shared by the front
// ends (parser.cpp, pddl.cpp).

#include <string>
#include <vector>

namespace kvp::knowledge::detail {

// Variables visible at one point: action parameters and quantified variables.
struct Scope {
  struct Var {
    std::string name;
    int slot;
    int type;
  };
  std::vector<Var> vars;
  int* slots = nullptr;    // the owner's slot counter (action, goal, init)
  bool wildcards = false;  // unknown variables become wildcard slots (LCW patterns)

  // Names by slot, for messages ("?o" rather than a slot number).
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& v : vars) {
      if (v.slot >= static_cast<int>(out.size())) out.resize(v.slot + 1);
      out[v.slot] = v.name;
    }
    return out;
  }

  const Var* find(const std::string& n) const {
    for (auto it = vars.rbegin(); it != vars.rend(); ++it) {
      if (it->name == n) return &*it;
    }
    return nullptr;
  }
  int bind(const std::string& n, int type) {
    int slot = (*slots)++;
    vars.push_back({n, slot, type});
    return slot;
  }
};

}  // namespace kvp::knowledge::detail
