#include "knowledge/reorder.h"

#include <algorithm>
#include <limits>

namespace kvp::knowledge {

bool repositionsOnly(const GroundAction& a) {
  if (a.sensing || a.effects.empty()) return false;
  return std::all_of(a.effects.begin(), a.effects.end(), [](const GroundEffect& e) {
    return e.kind == GroundEffect::Kind::kAssign || e.kind == GroundEffect::Kind::kUnassign;
  });
}

namespace {

bool step(const GroundTask& task, const GroundAction& a, const KState& s, KState& out) {
  return task.applicable(a, s) && task.apply(a, s, out);
}

bool sameCall(const GroundAction& a, const GroundAction& b) { return a.schema == b.schema && a.args == b.args; }

bool mentions(const GroundAction& a, const GroundAction& agent_move) {
  for (int c : agent_move.args) {
    if (std::find(a.args.begin(), a.args.end(), c) != a.args.end()) return true;
  }
  return false;
}

}  // namespace

std::optional<std::vector<int>> reorderStretch(const GroundTask& task, const std::vector<const GroundAction*>& stretch,
                                               const KState& start, std::size_t max_length,
                                               const std::function<bool(const KState&)>& fits_after) {
  std::vector<int> rest, moves;  // the other actions in order; the distinct repositioning ones
  for (int i = 0; i < static_cast<int>(stretch.size()); ++i) {
    if (!repositionsOnly(*stretch[i])) {
      rest.push_back(i);
    } else if (std::none_of(moves.begin(), moves.end(), [&](int m) { return sameCall(*stretch[m], *stretch[i]); })) {
      moves.push_back(i);
    }
  }
  std::vector<int> out;
  KState state = start, next;
  while (!rest.empty()) {
    if (out.size() + rest.size() > max_length) return std::nullopt;
    auto taken = std::find_if(rest.begin(), rest.end(), [&](int i) { return step(task, *stretch[i], state, next); });
    if (taken != rest.end()) {
      out.push_back(*taken);
      rest.erase(taken);
      state = std::move(next);
      continue;
    }
    // Nothing applies: the repositioning move that lets something apply,
    // for the agent the rest needs last.
    int chosen = -1;
    std::size_t chosen_need = 0;
    KState chosen_state;
    for (int m : moves) {
      KState after;
      if (!step(task, *stretch[m], state, after)) continue;
      const bool unblocks = std::any_of(rest.begin(), rest.end(), [&](int i) {
        KState probe;
        return step(task, *stretch[i], after, probe);
      });
      if (!unblocks) continue;
      auto need = std::find_if(rest.begin(), rest.end(), [&](int i) { return mentions(*stretch[i], *stretch[m]); });
      const std::size_t when =
          need == rest.end() ? std::numeric_limits<std::size_t>::max() : static_cast<std::size_t>(need - rest.begin());
      if (chosen < 0 || when > chosen_need) {
        chosen = m;
        chosen_need = when;
        chosen_state = std::move(after);
      }
    }
    if (chosen < 0) return std::nullopt;
    out.push_back(chosen);
    state = std::move(chosen_state);
  }
  // The end: as it is, or with repositioning moves added while they change something.
  while (!fits_after(state)) {
    if (out.size() >= max_length) return std::nullopt;
    auto move = std::find_if(moves.begin(), moves.end(),
                             [&](int m) { return step(task, *stretch[m], state, next) && !(next == state); });
    if (move == moves.end()) return std::nullopt;
    out.push_back(*move);
    state = std::move(next);
  }
  return out;
}

}  // namespace kvp::knowledge
