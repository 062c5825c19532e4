// When each action of a walk may start (start_waits.h).

#include "execution/start_waits.h"

#include <algorithm>
#include <map>
#include <set>

namespace kvp::execution {

std::vector<StartWaits> startWaits(const Schedule* schedule, const std::vector<int>& walk) {
  std::vector<StartWaits> out(walk.size());
  // The scheduled branches that agree with the whole walk; else the one
  // that agrees with the longest beginning of it. What a schedule places
  // depends only on what comes before it on the branch, so branches through
  // the same beginning place it alike.
  std::vector<const BranchSchedule*> agreeing;
  const BranchSchedule* longest = nullptr;
  std::size_t agreed = 0;
  if (schedule) {
    for (const BranchSchedule& b : schedule->branches) {
      std::size_t n = 0;
      while (n < walk.size() && n < b.actions.size() && b.actions[n].node == walk[n]) ++n;
      if (n == walk.size()) agreeing.push_back(&b);
      if (n > agreed || !longest) longest = &b, agreed = n;
    }
  }
  // Past where the walk left every scheduled branch, their actions are not
  // the walk's future: nothing waits for them.
  const bool left_them = agreeing.empty();
  if (left_them && longest) agreeing.push_back(longest);
  if (agreeing.empty()) agreed = 0;
  for (std::size_t k = 0; k < walk.size(); ++k) {
    StartWaits& w = out[k];
    if (k >= agreed) {
      for (std::size_t i = 0; i < k; ++i) w.ended.push_back(i);
      continue;
    }
    w.scheduled = true;
    w.start = agreeing.front()->actions[k].start;
    w.end = agreeing.front()->actions[k].end;
    std::set<std::size_t> ended;
    std::map<std::size_t, double> timed;
    for (const BranchSchedule* b : agreeing) {
      const ScheduledAction& me = b->actions[k];
      for (std::size_t i = 0; i < b->actions.size(); ++i) {
        if (i == k) continue;
        const ScheduledAction& other = b->actions[i];
        // Ends before it starts; of two instants at once, the earlier in plan order first.
        const bool before =
            other.end <= me.start + 1e-9 && (other.start < me.start || (other.start == me.start && i < k));
        if (!before) continue;
        if (i < agreed)
          ended.insert(i);
        else if (!left_them)
          w.hold = true;
      }
      for (int node : me.timed_with) {
        std::size_t i = 0;
        while (i < b->actions.size() && b->actions[i].node != node) ++i;
        if (i < agreed)
          timed[i] = me.start - b->actions[i].start;
        else if (!left_them)
          w.hold = true;
      }
    }
    w.ended.assign(ended.begin(), ended.end());
    for (const auto& [i, offset] : timed) w.timed.push_back({i, offset});
  }
  return out;
}

}  // namespace kvp::execution
