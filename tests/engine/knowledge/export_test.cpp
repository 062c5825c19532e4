// PDDL out: the deterministic fragment written as classical PDDL and read
// back by the PDDL front end, and the external-planner Planner run against
// a fake planner script (fake_planner.sh) that follows Fast Downward's
// conventions.

#include <gtest/gtest.h>

#include <filesystem>

#include "knowledge/pddl_export.h"
#include "knowledge/search/external.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

// A robot whose room is a function value; doors between rooms; a sensing
// action (dropped by the export) and a Kw precondition (taken as true).
const char* kRooms = R"(
domain rooms
type robot, room
predicate link(room, room)
predicate visited(room)
predicate lit(room)
function posOf(robot): room

action go(?r:robot, ?x:room, ?y:room)
preconds:
  K(posOf(?r) = ?x) & K(link(?x, ?y))
effects:
  add(Kf, posOf(?r) = ?y),
  add(Kf, visited(?y))

action look(?y:room)
preconds:
  !Kw(lit(?y))
effects:
  add(Kw, lit(?y))
)";

const char* kRoomsProblem = R"(
problem two for rooms
objects:
  r1: robot;
  a, b, c: room
init:
  K(posOf(r1) = a), K(link(a, b)), K(link(b, c))
goal: K(posOf(r1) = c) & K(visited(b))
)";

// The export of `f`'s task, read back as PDDL.
std::unique_ptr<testing::Fixture> roundTrip(const testing::Fixture& f, PddlExport* out = nullptr) {
  PddlExport x = exportPddl(f.task.domain, f.task.problem);
  if (out) *out = x;
  auto g = std::make_unique<testing::Fixture>();
  g->task = parseTask(x.domain, "exported-domain.pddl", std::string_view(x.problem), "exported-problem.pddl");
  g->ground = std::make_unique<GroundTask>(g->task.domain, g->task.problem);
  return g;
}

TEST(PddlExport, FunctionsBecomePredicatesAndTheFragmentSolves) {
  auto f = testing::Fixture::fromText(kRooms, kRoomsProblem);
  PddlExport x;
  auto g = roundTrip(*f, &x);
  EXPECT_NE(x.domain.find("(posOf ?a0 - robot ?value - room)"), std::string::npos) << x.domain;
  EXPECT_NE(x.domain.find("(when (posOf ?r ?old"), std::string::npos) << x.domain;  // the old value deleted
  EXPECT_EQ(x.domain.find(":action look"), std::string::npos) << x.domain;          // only senses
  EXPECT_NE(x.problem.find("(posOf r1 a)"), std::string::npos) << x.problem;
  ASSERT_EQ(x.notes.size(), 2u);
  PlanResult r = testing::planChecked(*g->ground, SearchKind::kBreadthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.toText(), "go(r1, a, b)\ngo(r1, b, c)\ndone\n");
}

TEST(PddlExport, AClassicalBenchmarkSurvivesTheRoundTrip) {
  std::string dir = testing::sharedPath("benchmarks/classical/gripper");
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir;
  auto f = testing::Fixture::fromFiles(dir + "/domain.pddl", dir + "/prob01.pddl");
  auto g = roundTrip(*f);
  EXPECT_EQ(g->ground->actions().size(), f->ground->actions().size());
  PlanResult a = plan(*f->ground, SearchKind::kDepthFirst), b = plan(*g->ground, SearchKind::kDepthFirst);
  ASSERT_EQ(a.status, PlanStatus::kSolved);
  ASSERT_EQ(b.status, PlanStatus::kSolved);
  EXPECT_EQ(a.plan.toText(), b.plan.toText());
}

TEST(PddlExport, ExternsNeedATable) {
  auto f = testing::Fixture::fromText(R"(
domain e
type thing
predicate held(thing)
extern canReach(thing)
action grab(?t:thing)
preconds: extern(canReach(?t))
effects: add(Kf, held(?t))
)",
                                      R"(
problem p for e
objects: x, y: thing
extern-table: canReach(x)
goal: K(held(x))
)");
  PddlExport x = exportPddl(f->task.domain, f->task.problem);
  EXPECT_NE(x.domain.find(":precondition (canReach ?t)"), std::string::npos) << x.domain;
  EXPECT_NE(x.problem.find("(canReach x)"), std::string::npos) << x.problem;
  EXPECT_EQ(x.problem.find("(canReach y)"), std::string::npos) << x.problem;
}

// --- the external planner ------------------------------------------------------

ExternalPlannerOptions fake(const std::string& mode) {
  ExternalPlannerOptions o;
  o.command = {testing::sourcePath("tests/engine/knowledge/fake_planner.sh")};
  o.args = {"--search", mode};
  return o;
}

TEST(ExternalPlanner, ReadsTheSasPlanBackIntoAValidPlan) {
  auto f = testing::Fixture::fromText(kRooms, kRoomsProblem);
  PlanResult r = ExternalPlanner(fake("good")).solve(*f->ground, {});
  ASSERT_EQ(r.status, PlanStatus::kSolved) << r.stats.limit;
  EXPECT_EQ(r.plan.toText(), "go(r1, a, b)\ngo(r1, b, c)\ndone\n");  // the task's spelling, not the planner's
  EXPECT_TRUE(validatePlan(*f->ground, r.plan).valid);
  r = ExternalPlanner(fake("anytime")).solve(*f->ground, {});
  ASSERT_EQ(r.status, PlanStatus::kSolved) << r.stats.limit;
  EXPECT_EQ(r.plan.shape().actions, 2);  // the last of sas_plan.1, sas_plan.2
}

TEST(ExternalPlanner, AWrongPlanUnsolvableTimeoutAndBrokenPlanner) {
  auto f = testing::Fixture::fromText(kRooms, kRoomsProblem);
  PlanResult r = ExternalPlanner(fake("wrong")).solve(*f->ground, {});
  EXPECT_EQ(r.status, PlanStatus::kUnsolvable);
  EXPECT_NE(r.stats.limit.find("does not hold at the knowledge level"), std::string::npos) << r.stats.limit;

  EXPECT_EQ(ExternalPlanner(fake("unsolvable")).solve(*f->ground, {}).status, PlanStatus::kUnsolvable);

  SearchLimits quick;
  quick.timeout_ms = 300;
  r = ExternalPlanner(fake("slow")).solve(*f->ground, quick);
  EXPECT_EQ(r.status, PlanStatus::kLimit);
  EXPECT_EQ(r.stats.limit, "time");
  EXPECT_LT(r.stats.time_ms, 5000);

  try {
    ExternalPlanner(fake("no-such-mode")).solve(*f->ground, {});
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown mode no-such-mode"), std::string::npos) << e.what();
  }
  ExternalPlannerOptions missing;
  missing.command = {"kvp-no-such-planner-on-path"};
  EXPECT_THROW(ExternalPlanner(missing).solve(*f->ground, {}), NotFoundError);
}

TEST(ExternalPlanner, SasPlanErrorsNameTheLine) {
  auto f = testing::Fixture::fromText(kRooms, kRoomsProblem);
  try {
    readSasPlan(*f->ground, "(go r1 a b)\n(fly r1 a c)\n", "sas_plan");
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.where().line, 2);
    EXPECT_NE(e.message().find("'fly' is not an action"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace kvp::knowledge
