// When each action of a walk may start (start_waits.h).

#include "execution/start_waits.h"

#include <algorithm>
#include <map>

namespace kvp::execution {

std::vector<StartWaits> startWaits(const Schedule* schedule, const std::vector<int>& walk) {
  std::vector<StartWaits> out(walk.size());
  // The scheduled branch that agrees with the longest beginning of the walk.
  // What a schedule places depends only on what comes before it on the
  // branch, so every branch through the same beginning places it alike.
  const BranchSchedule* branch = nullptr;
  std::size_t agreed = 0;
  if (schedule) {
    for (const BranchSchedule& b : schedule->branches) {
      std::size_t n = 0;
      while (n < walk.size() && n < b.actions.size() && b.actions[n].node == walk[n]) ++n;
      if (n > agreed) branch = &b, agreed = n;
      if (agreed == walk.size()) break;
    }
  }
  std::map<int, std::size_t> position;  // node -> walk position, within the agreed part
  for (std::size_t i = 0; i < agreed; ++i) position.emplace(walk[i], i);
  for (std::size_t k = 0; k < walk.size(); ++k) {
    StartWaits& w = out[k];
    if (k >= agreed) {
      for (std::size_t i = 0; i < k; ++i) w.ended.push_back(i);
      continue;
    }
    w.scheduled = true;
    const ScheduledAction& me = branch->actions[k];
    for (std::size_t i = 0; i < agreed; ++i) {
      if (i == k) continue;
      const ScheduledAction& other = branch->actions[i];
      // Ends before it starts; of two instants at once, the earlier in plan order first.
      const bool before =
          other.end <= me.start + 1e-9 && (other.start < me.start || (other.start == me.start && i < k));
      if (before) w.ended.push_back(i);
    }
    for (int node : me.timed_with) {
      auto it = position.find(node);
      if (it == position.end()) continue;
      w.timed.push_back({it->second, me.start - branch->actions[it->second].start});
    }
  }
  return out;
}

}  // namespace kvp::execution
