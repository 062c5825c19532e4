// The three searches against one another (an abstract suite over every
// Planner), and the limits every search must honour.

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "test_util.h"

namespace kvp::knowledge {
namespace {

using testing::Fixture;

std::unique_ptr<Fixture> bartender(int bottles) {
  char name[64];
  std::snprintf(name, sizeof name, "models/domains/bartender-symbolic/p%02d.kvp", bottles);
  return Fixture::fromFiles(testing::sourcePath("models/domains/bartender-symbolic/domain.kvp"),
                            testing::sourcePath(name));
}

class EverySearch : public ::testing::TestWithParam<SearchKind> {};

TEST_P(EverySearch, SolvesBartenderWithAHandOff) {
  auto f = bartender(1);
  PlanResult r = testing::planChecked(*f->ground, GetParam());
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  // The far-left bottle: left arm to the hand-off, right arm to the dishwasher.
  std::string text = r.plan.toText();
  auto at = [&](const std::string& s) { return text.find(s); };
  ASSERT_NE(at("pickUp(robotleft, bottle0, l0)"), std::string::npos) << text;
  ASSERT_NE(at("putDown(robotleft, bottle0, handoff)"), std::string::npos) << text;
  ASSERT_NE(at("pickUp(robotright, bottle0, handoff)"), std::string::npos) << text;
  ASSERT_NE(at("putDown(robotright, bottle0, dishwasher)"), std::string::npos) << text;
  EXPECT_LT(at("pickUp(robotleft, bottle0, l0)"), at("putDown(robotleft, bottle0, handoff)"));
  EXPECT_LT(at("putDown(robotleft, bottle0, handoff)"), at("pickUp(robotright, bottle0, handoff)"));
  EXPECT_EQ(r.plan.shape().branches, 1);
  EXPECT_EQ(r.plan.shape().leaves, 2);
}

TEST_P(EverySearch, SolvesFourBottlesAndIsDeterministic) {
  auto f = bartender(4);
  SearchLimits limits;
  limits.max_nodes = 500'000;
  PlanResult a = testing::planChecked(*f->ground, GetParam(), limits);
  ASSERT_EQ(a.status, PlanStatus::kSolved);
  EXPECT_EQ(a.plan.shape().leaves, 16);  // one per combination of empty and full
  auto g = bartender(4);
  PlanResult b = plan(*g->ground, GetParam(), limits);
  EXPECT_EQ(a.plan.toJson(), b.plan.toJson());
  EXPECT_EQ(a.stats.expanded, b.stats.expanded);
}

TEST_P(EverySearch, ReportsUnsolvable) {
  // Reachability removed from the hand-off: the empty far-left bottle cannot be cleared.
  std::string problem = readTextFile(testing::sourcePath("models/domains/bartender-symbolic/p01.kvp"));
  std::size_t at = problem.find("isReachable(handoff, robotright),");
  ASSERT_NE(at, std::string::npos);
  problem.erase(at, std::string("isReachable(handoff, robotright),").size());
  auto f =
      Fixture::fromText(readTextFile(testing::sourcePath("models/domains/bartender-symbolic/domain.kvp")), problem);
  PlanResult r = plan(*f->ground, GetParam());
  EXPECT_EQ(r.status, PlanStatus::kUnsolvable);
  EXPECT_TRUE(r.plan.empty());
}

TEST_P(EverySearch, StopsAtTheNodeLimit) {
  auto f = bartender(6);
  SearchLimits limits;
  limits.max_nodes = 5;
  PlanResult r = plan(*f->ground, GetParam(), limits);
  EXPECT_EQ(r.status, PlanStatus::kLimit);
  EXPECT_EQ(r.stats.limit, "nodes");
  EXPECT_LE(r.stats.expanded, 5);
}

TEST_P(EverySearch, StopsWhenCancelled) {
  auto f = bartender(8);
  std::atomic<bool> cancel{true};
  SearchLimits limits;
  limits.cancel = &cancel;
  limits.max_nodes = 100'000'000;
  PlanResult r = plan(*f->ground, GetParam(), limits);
  // DFS may find a plan for 8 bottles in fewer than the 256 expansions
  // between checks; every other outcome must be "cancelled".
  if (r.status != PlanStatus::kSolved) {
    EXPECT_EQ(r.status, PlanStatus::kCancelled);
  }
}

TEST_P(EverySearch, StopsAtTheTimeLimit) {
  auto f = bartender(8);
  SearchLimits limits;
  limits.timeout_ms = 1;
  limits.max_nodes = 100'000'000;
  PlanResult r = plan(*f->ground, GetParam(), limits);
  if (r.status != PlanStatus::kSolved) {
    EXPECT_EQ(r.status, PlanStatus::kLimit);
    EXPECT_EQ(r.stats.limit, "time");
  }
}

INSTANTIATE_TEST_SUITE_P(Searches, EverySearch,
                         ::testing::Values(SearchKind::kDepthFirst, SearchKind::kBreadthFirst, SearchKind::kBestFirst),
                         [](const auto& info) { return std::string(toString(info.param)); });

// Best-first with action costs (SearchLimits::costs) minimises the
// costliest branch's sum of them: around the lake in three cheap steps
// instead of across it in one dear one; without costs, the one step.
constexpr const char* kLake = R"(
domain lake
type place
predicate at(place)
predicate road(place, place)
action go(?a:place, ?b:place)
preconds: K(at(?a)) & K(road(?a, ?b))
effects: del(Kf, at(?a)), add(Kf, at(?b))
)";
constexpr const char* kLakeProblem = R"(
problem around for lake
objects: shore, north, east, far: place
init: K(at(shore)), K(road(shore, far)), K(road(shore, north)), K(road(north, east)), K(road(east, far))
goal: K(at(far))
)";

TEST(Search, BestFirstWithCostsMinimisesTheCostliestBranch) {
  auto f = testing::Fixture::fromText(kLake, kLakeProblem);
  const GroundTask& t = *f->ground;
  PlanResult plain = testing::planChecked(t, SearchKind::kBestFirst);
  ASSERT_EQ(plain.status, PlanStatus::kSolved);
  EXPECT_EQ(plain.plan.shape().depth, 1);
  SearchLimits limits;
  auto costs = std::make_shared<ActionCosts>();
  const int shore = t.domain().findConstant("shore"), far = t.domain().findConstant("far");
  costs->of = [&](const GroundTask&, const GroundAction& a, const KState&) {
    return a.args == std::vector<int>{shore, far} ? 10.0 : 1.0;
  };
  limits.costs = costs;
  PlanResult cheap = testing::planChecked(t, SearchKind::kBestFirst, limits);
  ASSERT_EQ(cheap.status, PlanStatus::kSolved);
  EXPECT_EQ(cheap.plan.shape().depth, 3) << cheap.plan.toText();
  // The other searches ignore costs.
  EXPECT_EQ(testing::planChecked(t, SearchKind::kBreadthFirst, limits).plan.shape().depth, 1);
}

TEST(Search, BreadthFirstFindsFewestSteps) {
  for (int n : {1, 2, 3, 4}) {
    auto f = bartender(n);
    PlanResult bfs = testing::planChecked(*f->ground, SearchKind::kBreadthFirst);
    PlanResult dfs = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
    ASSERT_EQ(bfs.status, PlanStatus::kSolved);
    ASSERT_EQ(dfs.status, PlanStatus::kSolved);
    // Each bottle: one sensing action; left ones four moves, right ones two.
    int left = (n + 1) / 2, right = n - left;
    EXPECT_EQ(bfs.plan.shape().depth, n + 4 * left + 2 * right) << n << " bottles";
    EXPECT_LE(bfs.plan.shape().depth, dfs.plan.shape().depth);
  }
}

// The anytime rounds (SolveOptions::anytime_ms): dfs finds an 11-step
// branch on unix p02; rounds bounded below it shorten it to what bfs finds,
// and the plan kept still validates. Without a budget, no rounds.
// models/domains/NAME/PROBLEM planned by solveTask with dfs (no improvement
// pass) and `anytime_ms`, or by `search`.
Solution solveDomainFile(const std::string& name, const std::string& problem, std::int64_t anytime_ms,
                         SearchKind search = SearchKind::kDepthFirst) {
  Task task = loadTask(testing::sourcePath("models/domains/" + name + "/domain.kvp"),
                       testing::sourcePath("models/domains/" + name + "/" + problem));
  TableExterns externs = problemExterns(task);
  SolveOptions o;
  o.search = search;
  o.improve = false;
  o.anytime_ms = anytime_ms;
  return solveTask(task, &externs, o);
}

TEST(Solve, AnytimeRoundsShortenTheLongestBranchWithinTheirBudget) {
  const Solution plain = solveDomainFile("unix", "p02.kvp", 0);
  ASSERT_EQ(plain.result.status, PlanStatus::kSolved);
  EXPECT_FALSE(plain.anytime);
  const Solution any = solveDomainFile("unix", "p02.kvp", 20'000);
  ASSERT_EQ(any.result.status, PlanStatus::kSolved);
  ASSERT_TRUE(any.anytime);
  EXPECT_EQ(any.anytime->depth_before, plain.result.plan.shape().depth);
  EXPECT_LT(any.result.plan.shape().depth, plain.result.plan.shape().depth);
  EXPECT_EQ(any.anytime->depth_after, any.result.plan.shape().depth);
  EXPECT_GE(any.anytime->rounds, 2);
  ASSERT_TRUE(any.check);
  EXPECT_TRUE(any.check->valid) << any.check->str();
  // Its rounds ended by finding none shorter: as short as bfs's.
  EXPECT_TRUE(any.anytime->complete);
  const Solution bfs = solveDomainFile("unix", "p02.kvp", 0, SearchKind::kBreadthFirst);
  ASSERT_EQ(bfs.result.status, PlanStatus::kSolved);
  EXPECT_EQ(any.result.plan.shape().depth, bfs.result.plan.shape().depth);
}

// A round that the budget cuts short keeps the plan it had and says so:
// on bartender-symbolic p05 a round below dfs's plan searches for seconds.
TEST(Solve, AnAnytimeRoundCutByItsBudgetKeepsThePlanItHad) {
  const Solution s = solveDomainFile("bartender-symbolic", "p05.kvp", 50);
  ASSERT_EQ(s.result.status, PlanStatus::kSolved);
  ASSERT_TRUE(s.anytime);
  EXPECT_FALSE(s.anytime->complete);
  EXPECT_EQ(s.anytime->rounds, 1);
  EXPECT_EQ(s.anytime->depth_after, s.anytime->depth_before);
  EXPECT_EQ(s.result.plan.shape().depth, s.anytime->depth_before);
  ASSERT_TRUE(s.check);
  EXPECT_TRUE(s.check->valid);
}

TEST(Search, DepthLimitIsALimitNotUnsolvable) {
  auto f = bartender(1);
  SearchLimits limits;
  limits.max_depth = 3;  // the plan needs 5
  for (SearchKind k : {SearchKind::kDepthFirst, SearchKind::kBreadthFirst, SearchKind::kBestFirst}) {
    PlanResult r = plan(*f->ground, k, limits);
    EXPECT_EQ(r.status, PlanStatus::kLimit) << toString(k);
    EXPECT_EQ(r.stats.limit, "depth") << toString(k);
  }
}

TEST(Search, LazyBranchingFindsTheSamePlanDepth) {
  auto f = bartender(2);
  SearchLimits lazy;
  lazy.eager_branching = false;
  PlanResult a = testing::planChecked(*f->ground, SearchKind::kBreadthFirst, lazy);
  PlanResult b = testing::planChecked(*f->ground, SearchKind::kBreadthFirst);
  ASSERT_EQ(a.status, PlanStatus::kSolved);
  EXPECT_EQ(a.plan.shape().depth, b.plan.shape().depth);
  EXPECT_GE(a.stats.expanded, b.stats.expanded);
}

TEST(Search, ExternsAreCalledOncePerGroundCallAndCounted) {
  auto f = bartender(2);
  // 4 locations x 2 robots: every isReachable call made at most once.
  testing::planChecked(*f->ground, SearchKind::kBreadthFirst);
  EXPECT_LE(f->ground->externCalls(), 8);
  EXPECT_GT(f->ground->externCalls(), 0);
  auto counts = f->ground->externCountsByName();
  ASSERT_EQ(counts.size(), 1u);
  EXPECT_EQ(counts[0].first, "isReachable");
  EXPECT_EQ(counts[0].second.first, f->ground->externCalls());
}

TEST(Search, LazyExternsAreCachedDuringSearch) {
  std::string domain = readTextFile(testing::sourcePath("models/domains/bartender-symbolic/domain.kvp"));
  std::string problem = readTextFile(testing::sourcePath("models/domains/bartender-symbolic/p02.kvp"));
  GroundingOptions lazy;
  lazy.eager_externs = false;
  auto f = Fixture::fromText(domain, problem, lazy);
  PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_LE(f->ground->externCalls(), 8);
  EXPECT_GT(f->ground->externCacheHits(), 0);
}

TEST(Search, UnknownExternIsALoadError) {
  Task t = parseTask("type t\nextern cached far(t)\nconstant c: t\ngoal: K(extern(far(c)))", "d.kvp",
                     std::string_view("problem p"), "p.kvp");
  TableExterns none;
  EXPECT_THROW(GroundTask(t.domain, t.problem, &none), TypeError);
  EXPECT_THROW(GroundTask(t.domain, t.problem, nullptr), TypeError);
}

}  // namespace
}  // namespace kvp::knowledge
