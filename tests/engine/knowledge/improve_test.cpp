// The improvement pass (improve.h) and the re-ordering of stretches
// (reorder.h): properties on plans of the test domains with detours put in
// at random, and a stretch whose parks re-ordering takes out.

#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <random>

#include "knowledge/improve.h"
#include "knowledge/reorder.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

// A copy of `plan` with action `a` put in before node `at`, on the edges
// into it from node `from` only (the root when from < 0).
Plan withDetour(const Plan& plan, int from, int at, const GroundTask& task, const GroundAction& a) {
  Plan out = plan;
  std::vector<std::string> args;
  for (int c : a.args) args.push_back(task.constantName(c));
  const int d = out.addAction(task.domain().actions[static_cast<std::size_t>(a.schema)].name, std::move(args), at);
  if (from < 0) {
    out.root = d;
  } else {
    PlanNode& n = out.nodes[static_cast<std::size_t>(from)];
    if (n.kind == PlanNode::Kind::kAction && n.next == at) n.next = d;
    for (auto& [label, child] : n.on) {
      if (child == at) child = d;
    }
  }
  return out;
}

// A random detour: down a random branch of `plan`, at a random node, an
// action that applies in the state the plan is in there and one that
// brings it back to that very state, put in on that edge only (so the
// plan stays valid); nothing where no such pair is found.
std::optional<Plan> randomDetour(const Plan& plan, const GroundTask& task, std::mt19937& rng) {
  std::vector<std::pair<int, int>> places;  // (from, to) edges down the branch, from -1 (the root)
  std::vector<KState> states;
  KState s = task.initial();
  for (int from = -1, at = plan.root; at >= 0;) {
    places.emplace_back(from, at);
    states.push_back(s);
    const PlanNode& n = plan.nodes[static_cast<std::size_t>(at)];
    if (n.kind == PlanNode::Kind::kDone) break;
    const ResolvedNode r = resolveNode(task, n);
    if (!r.ok) break;
    if (n.kind == PlanNode::Kind::kAction) {
      KState next;
      if (!task.applicable(r.action, s) || !task.apply(r.action, s, next)) break;
      s = std::move(next);
      from = at, at = n.next;
      continue;
    }
    std::vector<std::pair<std::string, KState>> outcomes;
    task.branchOutcomes(s, r.branch, outcomes);
    if (outcomes.empty()) break;
    auto& [label, child] = outcomes[std::uniform_int_distribution<std::size_t>(0, outcomes.size() - 1)(rng)];
    auto on = std::find_if(n.on.begin(), n.on.end(), [&](const auto& e) { return e.first == label; });
    if (on == n.on.end()) break;
    s = std::move(child);
    from = at, at = on->second;
  }
  const std::size_t k = std::uniform_int_distribution<std::size_t>(0, places.size() - 1)(rng);
  const KState& here = states[k];
  std::vector<std::pair<const GroundAction*, const GroundAction*>> pairs;
  for (const GroundAction& a : task.actions()) {
    KState there, back;
    if (!task.applicable(a, here) || !task.apply(a, here, there)) continue;
    for (const GroundAction& b : task.actions()) {
      if (task.applicable(b, there) && task.apply(b, there, back) && back == here) pairs.emplace_back(&a, &b);
    }
  }
  if (pairs.empty()) return std::nullopt;
  const auto& [go, come_back] = pairs[std::uniform_int_distribution<std::size_t>(0, pairs.size() - 1)(rng)];
  Plan out = withDetour(plan, places[k].first, places[k].second, task, *come_back);
  const int back_node = static_cast<int>(out.nodes.size()) - 1;
  return withDetour(out, places[k].first, back_node, task, *go);
}

struct Case {
  const char* domain;
  const char* problem;
};

class ImproveProperty : public ::testing::TestWithParam<Case> {};

// Domains whose actions can be undone (a pick-up by a put-down, a cd by
// another, a switch by a switch back), where a random detour exists.
// Valid plans with one to three random detours put in (an action and one
// that undoes it): the pass returns a valid plan, never deeper than the one
// it was given; with one detour, never deeper than the plan before it (the
// pair can always go again).
TEST_P(ImproveProperty, DetouredPlansComeBackValidAndNoLonger) {
  const Case c = GetParam();
  auto f =
      testing::Fixture::fromFiles(testing::sourcePath(std::string("models/domains/") + c.domain + "/domain.kvp"),
                                  testing::sourcePath(std::string("models/domains/") + c.domain + "/" + c.problem));
  const PlanResult found = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  ASSERT_EQ(found.status, PlanStatus::kSolved);
  std::mt19937 rng(7);
  int detoured = 0;
  for (int trial = 0; trial < 400 && detoured < 12; ++trial) {
    Plan plan = found.plan;
    const int inserts = 1 + trial % 3;
    bool valid = true;
    for (int k = 0; k < inserts && valid; ++k) {
      std::optional<Plan> detour = randomDetour(plan, *f->ground, rng);
      valid = detour && validatePlan(*f->ground, *detour).valid;
      if (valid) plan = std::move(*detour);
    }
    if (!valid) continue;
    ++detoured;
    ImproveStats stats;
    ImproveOptions options;
    options.timeout_ms = 0;  // no time limit: the same result on a loaded machine
    const Plan better = improvePlan(*f->ground, plan, options, &stats);
    const PlanCheck check = validatePlan(*f->ground, better);
    EXPECT_TRUE(check.valid) << c.domain << " trial " << trial << ": " << check.str() << "\n" << better.toText();
    EXPECT_LE(better.shape().depth, plan.shape().depth) << c.domain << " trial " << trial;
    if (inserts == 1) {
      EXPECT_LE(better.shape().depth, found.plan.shape().depth) << c.domain << " trial " << trial;
    }
    EXPECT_TRUE(stats.complete);
    // Stopped at any point by its replay budget, the pass still returns a
    // valid plan (what it had improved so far).
    ImproveOptions cut = options;
    cut.max_replayed = 1 + static_cast<std::int64_t>(rng() % 200);
    ImproveStats cut_stats;
    const Plan partial = improvePlan(*f->ground, plan, cut, &cut_stats);
    EXPECT_TRUE(validatePlan(*f->ground, partial).valid)
        << c.domain << " trial " << trial << " cut at " << cut.max_replayed;
    EXPECT_LE(partial.shape().depth, plan.shape().depth);
    EXPECT_GT(stats.removed, 0) << c.domain << " trial " << trial << ": nothing taken out of\n" << plan.toText();
  }
  EXPECT_GT(detoured, 0) << c.domain << ": no random detour kept the plan valid";
}

INSTANTIATE_TEST_SUITE_P(Domains, ImproveProperty,
                         ::testing::Values(Case{"bartender-symbolic", "p02.kvp"}, Case{"bartender-symbolic", "p03.kvp"},
                                           Case{"bartender-symbolic", "p05.kvp"}, Case{"unix", "p02.kvp"},
                                           Case{"unix", "p01.kvp"}, Case{"lights", "p02.kvp"},
                                           Case{"lights", "p03.kvp"}),
                         [](const auto& info) {
                           std::string name = std::string(info.param.domain) + "_" + info.param.problem;
                           for (char& ch : name) {
                             if (ch == '-' || ch == '.') ch = '_';
                           }
                           return name;
                         });

// Two arms pass a block along a line of places: a at the start, h the
// hand-over place, the goal place g. A hand waits above the place it last
// used (at), blocking it for the other arm until it moves: park, or another
// pick-up.
constexpr const char* kRelay = R"(
domain relay
type arm, place, block
predicate handEmpty(arm)
predicate holding(arm, block)
predicate clear(place)
predicate reaches(arm, place)
predicate other(arm, arm)
function where(block): place
function at(arm): place
constant home: place

action pick(?r:arm, ?o:arm, ?b:block, ?p:place)
preconds: K(?p = where(?b)) & K(handEmpty(?r)) & K(reaches(?r, ?p)) & K(other(?r, ?o)) & K(at(?o) != ?p)
effects: del(Kf, ?p = where(?b)), del(Kf, handEmpty(?r)), add(Kf, holding(?r, ?b)), add(Kf, clear(?p)),
  add(Kf, at(?r) = ?p)

action put(?r:arm, ?o:arm, ?b:block, ?p:place)
preconds: K(holding(?r, ?b)) & K(clear(?p)) & K(reaches(?r, ?p)) & K(other(?r, ?o)) & K(at(?o) != ?p)
effects: add(Kf, ?p = where(?b)), del(Kf, holding(?r, ?b)), add(Kf, handEmpty(?r)), del(Kf, clear(?p)),
  add(Kf, at(?r) = ?p)

action park(?r:arm)
preconds: K(at(?r) != home)
effects: add(Kf, at(?r) = home)
)";
constexpr const char* kRelayProblem = R"(
problem relay1 for relay
objects:
  left, right: arm;
  a1, a2, h, g, g2: place;
  b1, b2: block
init:
  K(handEmpty(left)), K(handEmpty(right)), K(other(left, right)), K(other(right, left)),
  K(reaches(left, a1)), K(reaches(left, a2)), K(reaches(left, h)), K(reaches(right, h)), K(reaches(right, g)),
  K(reaches(right, g2)),
  K(where(b1) = a1), K(where(b2) = a2), K(clear(h)), K(clear(g)), K(clear(g2)),
  K(at(left) = home), K(at(right) = home)
goal: K(where(b1) = g) & K(where(b2) = g2)
)";

TEST(Reorder, AnArmPicksUpItsNextBlockInsteadOfParking) {
  auto f = testing::Fixture::fromText(kRelay, kRelayProblem);
  const GroundTask& t = *f->ground;
  auto act = [&](const std::string& name, const std::vector<std::string>& args) {
    std::vector<int> ids;
    for (const auto& a : args) ids.push_back(t.domain().findConstant(a));
    const int i = t.findGroundAction(name, ids);
    EXPECT_GE(i, 0) << name;
    return &t.actions()[static_cast<std::size_t>(i)];
  };
  EXPECT_TRUE(repositionsOnly(*act("park", {"left"})));
  EXPECT_FALSE(repositionsOnly(*act("pick", {"left", "right", "b1", "a1"})));
  // One block after the other, each arm parking to clear the hand-over.
  const std::vector<const GroundAction*> stretch{
      act("pick", {"left", "right", "b1", "a1"}), act("put", {"left", "right", "b1", "h"}), act("park", {"left"}),
      act("pick", {"right", "left", "b1", "h"}),  act("put", {"right", "left", "b1", "g"}), act("park", {"right"}),
      act("pick", {"left", "right", "b2", "a2"}), act("put", {"left", "right", "b2", "h"}), act("park", {"left"}),
      act("pick", {"right", "left", "b2", "h"}),  act("put", {"right", "left", "b2", "g2"})};
  auto order =
      reorderStretch(t, stretch, t.initial(), stretch.size() - 1, [&](const KState& s) { return t.isGoal(s); });
  ASSERT_TRUE(order.has_value());
  // The left arm takes b2 instead of parking; one park stays, before the right arm's second pick-up.
  std::vector<std::string> calls;
  KState s = t.initial(), next;
  for (int i : *order) {
    const GroundAction& a = *stretch[static_cast<std::size_t>(i)];
    ASSERT_TRUE(t.applicable(a, s)) << t.actionName(a);
    ASSERT_TRUE(t.apply(a, s, next));
    s = next;
    calls.push_back(t.actionName(a));
  }
  EXPECT_TRUE(t.isGoal(s));
  EXPECT_EQ(calls, (std::vector<std::string>{"pick(left, right, b1, a1)", "put(left, right, b1, h)",
                                             "pick(left, right, b2, a2)", "pick(right, left, b1, h)",
                                             "put(right, left, b1, g)", "put(left, right, b2, h)", "park(left)",
                                             "pick(right, left, b2, h)", "put(right, left, b2, g2)"}));
  // Not shorter than this: nothing.
  EXPECT_FALSE(reorderStretch(t, stretch, t.initial(), 8, [&](const KState& x) { return t.isGoal(x); }).has_value());
  // An end the rest of the plan does not accept (the left arm must be home, and is): parks added.
  auto home = reorderStretch(t, stretch, t.initial(), stretch.size() - 1, [&](const KState& x) {
    return t.isGoal(x) &&
           t.value(x, t.findFunction("at", {t.domain().findConstant("right")})) == t.domain().findConstant("home");
  });
  ASSERT_TRUE(home.has_value());
  EXPECT_EQ(home->size(), 10u);
  EXPECT_EQ(t.actionName(*stretch[static_cast<std::size_t>(home->back())]), "park(right)");
}

}  // namespace
}  // namespace kvp::knowledge
