// Schedules with the arms at once (kvp/schedule.h) on the bartender plan:
// every branch re-checked densely on its clock; overlaps where swept
// volumes meet only when their timing keeps the arms apart; and a wrong
// schedule (an arm reaching the hand-off while the other still stands there)
// caught by the re-check.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "knowledge/parser.h"
#include "kvp/session.h"
#include "test_util.h"

namespace kvp {
namespace {

std::shared_ptr<const Session> bartender() {
  SessionOptions o;
  o.cache_folder = (std::filesystem::temp_directory_path() / "kvp_kvp_test_volumes").string();
  std::filesystem::create_directories(o.cache_folder);
  return Session::create(std::make_shared<const Scene>(Scene::fromFile(test::bartenderScene())), o);
}

knowledge::Domain domain() {
  knowledge::Domain d;
  knowledge::parseInto(d, test::readFile(test::bartenderDir() + "/domain.kvp"), "domain.kvp");
  return d;
}

const ScheduledAction* find(const BranchSchedule& b, const std::string& call) {
  for (const ScheduledAction& a : b.actions)
    if (a.call == call) return &a;
  return nullptr;
}

TEST(Schedule, EveryBranchKeepsTheArmsApartAndOverlapsWhereItCan) {
  const auto s = bartender();
  const ScenePlanResult r = s->plan(domain());
  ASSERT_EQ(r.result.status, knowledge::PlanStatus::kSolved);
  ASSERT_TRUE(r.schedule);
  const Schedule& schedule = *r.schedule;
  EXPECT_EQ(schedule.branch_count, r.result.plan.shape().leaves);
  ASSERT_EQ(static_cast<std::int64_t>(schedule.branches.size()), schedule.branch_count);
  bool overlapped = false;
  for (const BranchSchedule& b : schedule.branches) {
    EXPECT_EQ(s->recheckSchedule(r, b), "");
    EXPECT_LE(b.makespan, b.sequential + 1e-9);
    double sum = 0;
    for (const ScheduledAction& a : b.actions) {
      EXPECT_GE(a.end, a.start);
      sum += a.end - a.start;
    }
    EXPECT_NEAR(sum, b.sequential, 1e-6);
    overlapped |= b.makespan < b.sequential - 1.0;
    // The hand-off: the right arm picks the bottle up only after the left
    // one has put it down.
    for (const char* bottle : {"bottle0", "bottle1"}) {
      const ScheduledAction* put = find(b, std::string("putDown(robotleft, ") + bottle + ", handoff)");
      const ScheduledAction* pick = find(b, std::string("pickUp(robotright, ") + bottle + ", handoff)");
      if (put && pick) {
        EXPECT_GE(pick->start, put->end - 1e-9) << bottle;
      }
    }
  }
  EXPECT_TRUE(overlapped) << "no branch runs the arms at once";
  // Swept volumes meet somewhere (the arms share the hand-off), and some
  // overlaps stand only because their timing keeps the arms apart: those
  // branches passed the dense re-check above.
  EXPECT_GT(schedule.volumes_met, 0);
  EXPECT_GT(schedule.time_separated, 0);
  EXPECT_GT(schedule.volume_waits, 0);
  // In the plan JSON.
  const auto j = toJson(r);
  ASSERT_TRUE(j.contains("schedule"));
  EXPECT_EQ(j["schedule"]["branches"].size(), schedule.branches.size());
  EXPECT_TRUE(j["schedule"]["branches"][0]["actions"][0].contains("start_s"));
}

// The branch with these outcomes ("t"/"f" per bottle0..2), or null.
const BranchSchedule* branchOf(const Schedule& s, const std::string& outcomes) {
  for (const BranchSchedule& b : s.branches) {
    std::map<std::string, std::string> o(b.outcomes.begin(), b.outcomes.end());
    std::string key;
    for (const char* bottle : {"bottle0", "bottle1", "bottle2"})
      key += o[std::string("isEmptyBottle(") + bottle + ")"] == "true" ? "t" : "f";
    if (key == outcomes) return &b;
  }
  return nullptr;
}

std::multiset<std::string> calls(const BranchSchedule& b) {
  std::multiset<std::string> out;
  for (const ScheduledAction& a : b.actions) out.insert(a.call);
  return out;
}

TEST(Schedule, ArrangedForTheArmsAtOnceTheRightArmServesAnotherBottleWhileTheHandOffWaits) {
  const auto s = bartender();
  ScenePlanRequest in_order;
  in_order.arrange = false;
  const ScenePlanResult plain = s->plan(domain(), in_order);
  const ScenePlanResult arranged = s->plan(domain());
  ASSERT_TRUE(plain.schedule && arranged.schedule);
  EXPECT_EQ(plain.schedule->episode_swaps, 0);
  EXPECT_GT(arranged.schedule->episode_swaps, 0) << arranged.schedule->kept_in_plan_order;
  EXPECT_EQ(arranged.schedule->kept_in_plan_order, "");
  ASSERT_TRUE(arranged.check);
  EXPECT_TRUE(arranged.check->valid) << arranged.check->str();
  EXPECT_NEAR(arranged.schedule->plan_order_makespan, plain.schedule->worst_makespan, 1e-6);
  EXPECT_LT(arranged.schedule->worst_makespan, plain.schedule->worst_makespan - 5.0);
  // The demo's branch (bottle0 and bottle2 empty): in the plan's order the
  // right arm does the hand-off of bottle0 first and nothing overlaps;
  // arranged, it clears bottle2 while the left arm brings bottle0.
  const BranchSchedule* before = branchOf(*plain.schedule, "tft");
  const BranchSchedule* after = branchOf(*arranged.schedule, "tft");
  ASSERT_TRUE(before && after);
  EXPECT_GT(before->makespan / before->sequential, 0.9);
  EXPECT_LE(after->makespan / after->sequential, 0.65) << toText(*arranged.schedule);
  EXPECT_NE(toText(*arranged.schedule).find("episode swaps"), std::string::npos) << toText(*arranged.schedule);
  EXPECT_EQ(toText(*plain.schedule).find("arranged"), std::string::npos);
  // Every branch does the same work as in the plan's order, re-checked.
  for (const BranchSchedule& b : arranged.schedule->branches) {
    std::string key;
    for (const auto& [fact, outcome] : b.outcomes) key += outcome == "true" ? "t" : "f";
    const BranchSchedule* same = branchOf(*plain.schedule, key);
    ASSERT_TRUE(same) << key;
    EXPECT_EQ(calls(b), calls(*same)) << key;
    EXPECT_LE(b.makespan, same->makespan + 1e-6) << key;
    EXPECT_EQ(s->recheckSchedule(arranged, b), "") << key;
  }
  EXPECT_EQ(s->recheck(arranged.result.plan, arranged), "");
}

// Re-ordered around sensing (the default), the left arm puts bottle0 down
// at the hand-off and goes straight on for bottle1, through home, without
// parking. The right arm takes the hand-off once the left one has passed
// home (plus the slack), not only when it has reached bottle1: the
// scheduler tries the time at which the stretches of the two motions whose
// swept volumes meet are apart, and the dense re-check confirms it. So the
// re-ordered plan's slowest branch is no slower than the search's order.
TEST(Schedule, AnArmTakesTheHandOffOnceTheOtherHasPassedHomeOnItsWayOut) {
  const auto s = bartender();
  ScenePlanRequest in_order;
  in_order.reorder = false;
  const ScenePlanResult plain = s->plan(domain(), in_order);
  const ScenePlanResult r = s->plan(domain());
  ASSERT_TRUE(r.improved && plain.schedule && r.schedule);
  EXPECT_GT(r.improved->reordered, 0);
  int overlapped = 0;
  for (const BranchSchedule& b : r.schedule->branches) {
    EXPECT_EQ(s->recheckSchedule(r, b), "");
    const ScheduledAction* put = find(b, "putDown(robotleft, bottle0, handoff)");
    const ScheduledAction* next = find(b, "pickUp(robotleft, bottle1, left_back)");
    const ScheduledAction* take = find(b, "pickUp(robotright, bottle0, handoff)");
    if (!put || !next || !take || std::abs(next->start - put->end) > 1e-9) continue;
    EXPECT_GT(take->start, next->start) << toText(*r.schedule);
    if (take->start < next->end - 1.0) ++overlapped;
  }
  EXPECT_GT(overlapped, 0) << toText(*r.schedule);
  EXPECT_LE(r.schedule->worst_makespan, plain.schedule->worst_makespan + 1e-6);
}

TEST(Schedule, TheReCheckCatchesAnArmReachingTheHandOffWhileTheOtherStandsThere) {
  const auto s = bartender();
  ScenePlanResult r = s->plan(domain());
  ASSERT_TRUE(r.schedule);
  const BranchSchedule* full = nullptr;
  for (const BranchSchedule& b : r.schedule->branches)
    if (find(b, "putDown(robotleft, bottle0, handoff)") && find(b, "pickUp(robotright, bottle0, handoff)")) full = &b;
  ASSERT_TRUE(full);
  const ScheduledAction put = *find(*full, "putDown(robotleft, bottle0, handoff)");
  ScheduledAction pick = *find(*full, "pickUp(robotright, bottle0, handoff)");
  // The right arm goes for the hand-off the moment the left one has put the
  // bottle there, without the left arm's park in between. So that only the
  // geometry can catch it, the pick names neither the bottle nor the place.
  knowledge::PlanNode& node = r.result.plan.nodes[static_cast<std::size_t>(pick.node)];
  node.args = {"robotright", "somebottle", "someplace"};
  pick.start = put.end;
  pick.end = pick.start + (find(*full, "pickUp(robotright, bottle0, handoff)")->end -
                           find(*full, "pickUp(robotright, bottle0, handoff)")->start);
  BranchSchedule wrong;
  wrong.actions = {put, pick};
  wrong.makespan = pick.end;
  const std::string failure = s->recheckSchedule(r, wrong);
  EXPECT_NE(failure.find("robotleft"), std::string::npos) << failure;
  EXPECT_NE(failure.find("robotright"), std::string::npos) << failure;
  // The same two, as the schedule has them (the park in between), pass.
  BranchSchedule right;
  right.actions = {put, *find(*full, "park(robotleft)"), *find(*full, "pickUp(robotright, bottle0, handoff)")};
  right.makespan = right.actions.back().end;
  EXPECT_EQ(s->recheckSchedule(r, right), "");
  // One arm doing two things at once is caught too.
  BranchSchedule doubled;
  ScheduledAction again = *find(*full, "park(robotleft)");
  again.start = put.start, again.end = put.start + (again.end - again.start);
  doubled.actions = {put, again};
  doubled.makespan = std::max(put.end, again.end);
  EXPECT_NE(s->recheckSchedule(r, doubled).find("same arm"), std::string::npos);
  // Options that would never end a check are refused.
  ScheduleOptions never;
  never.step = 0;
  EXPECT_THROW(s->recheckSchedule(r, right, never), ValidationError);
  ScenePlanRequest request;
  request.schedule_options.margin = 0;
  EXPECT_THROW(s->plan(domain(), request), ValidationError);
}

}  // namespace
}  // namespace kvp
