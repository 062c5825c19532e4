// The world-level validator: initial worlds from :init (unknown, oneof, or),
// plans run world by world, and the wrong plans it must reject.

#include <gtest/gtest.h>

#include <filesystem>

#include "knowledge/search/belief_search.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

// A robot at `a` must reach the room behind the open door; one of two doors
// is open (oneof), and it can look at a door from `a`.
const char* kDoors = R"((define (domain doors)
  (:types room)
  (:predicates (at ?r - room) (open ?r - room) (seen ?r - room))
  (:action look
    :parameters (?r - room)
    :precondition (at a)
    :effect (seen ?r)
    :observe (open ?r))
  (:action go
    :parameters (?r - room)
    :precondition (and (at a) (open ?r))
    :effect (and (not (at a)) (at ?r)))))";

const char* kDoorsProblem = R"((define (problem two) (:domain doors)
  (:objects a left right - room)
  (:init (at a) (oneof (open left) (open right)))
  (:goal (or (at left) (at right)))))";

WorldModel doors() { return WorldModel::fromPddl(kDoors, "d.pddl", std::string_view(kDoorsProblem), "p.pddl"); }

// look(left); branch on open(left): true -> go(left), false -> go(right).
Plan lookThenGo(bool swapped = false, bool sense = true) {
  Plan p;
  int done1 = p.addDone(), done2 = p.addDone();
  int go_left = p.addAction("go", {"left"}, done1);
  int go_right = p.addAction("go", {"right"}, done2);
  int branch = p.addBranch("open(left)", false,
                           {{"true", swapped ? go_right : go_left}, {"false", swapped ? go_left : go_right}});
  p.root = sense ? p.addAction("look", {"left"}, branch) : branch;
  return p;
}

TEST(World, ARightPlanIsValidInEveryWorld) {
  WorldCheck c = doors().validate(lookThenGo());
  EXPECT_TRUE(c.valid()) << c.str();
  EXPECT_EQ(c.worlds, 2);
  EXPECT_EQ(c.runs, 2);
  EXPECT_EQ(doors().countWorlds(), 2);
}

TEST(World, AWrongBranchFailsItsPrecondition) {
  WorldCheck c = doors().validate(lookThenGo(/*swapped=*/true));
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid) << c.str();
  EXPECT_NE(c.message.find("the precondition of go(right) does not hold: open(right) is false"), std::string::npos)
      << c.str();
  EXPECT_NE(c.path.find("open(left)=true"), std::string::npos) << c.path;
  EXPECT_NE(c.world.find("open(left)"), std::string::npos) << c.world;
}

TEST(World, ABranchWithoutSensingIsNotJustified) {
  WorldCheck c = doors().validate(lookThenGo(false, /*sense=*/false));
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid) << c.str();
  EXPECT_NE(c.message.find("not justified"), std::string::npos) << c.str();
  EXPECT_NE(c.message.find("sensing action is missing"), std::string::npos) << c.str();
}

TEST(World, SensingAnotherAtomDoesNotJustifyTheBranch) {
  Plan p = lookThenGo();
  p.nodes[p.root].args = {"a"};  // look(a) observes open(a), which says nothing about the doors
  WorldCheck c = doors().validate(p);
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid) << c.str();
  EXPECT_NE(c.message.find("not justified"), std::string::npos) << c.str();
}

TEST(World, AViolatedPreconditionAndAMissedGoal) {
  Plan p;
  p.root = p.addAction("go", {"left"}, p.addDone());  // left is open in one world only
  WorldCheck c = doors().validate(p);
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid);
  EXPECT_EQ(c.node, p.root);
  EXPECT_NE(c.message.find("open(left) is false"), std::string::npos) << c.str();

  Plan q;
  q.root = q.addAction("look", {"left"}, q.addDone());
  c = doors().validate(q);
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid);
  EXPECT_NE(c.message.find("the goal does not hold"), std::string::npos) << c.str();
}

TEST(World, AMissingOutcomeAndUnknownNamesAreInvalidNotErrors) {
  Plan p = lookThenGo();
  p.nodes[p.nodes[p.root].next].on.pop_back();  // no "false" child
  WorldCheck c = doors().validate(p);
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid);
  EXPECT_NE(c.message.find("no branch for outcome 'false'"), std::string::npos) << c.str();

  for (auto [action, arg, what] :
       {std::tuple{"fly", "left", "no action 'fly'"}, std::tuple{"go", "kitchen", "no object 'kitchen'"}}) {
    Plan q;
    q.root = q.addAction(action, {arg}, q.addDone());
    c = doors().validate(q);
    ASSERT_EQ(c.status, WorldCheck::Status::kInvalid);
    EXPECT_NE(c.message.find(what), std::string::npos) << c.str();
  }
}

TEST(World, InitWorldsFromUnknownOneofAndOr) {
  auto count = [](const std::string& init, std::int64_t max = 1 << 16) {
    std::string d = "(define (domain d) (:predicates (p ?x) (q)) (:action noop :effect (q)))";
    std::string p = "(define (problem x) (:domain d) (:objects a b c) (:init " + init + ") (:goal (q)))";
    return WorldModel::fromPddl(d, "d.pddl", std::string_view(p), "p.pddl").countWorlds(max);
  };
  EXPECT_EQ(count("(p a)"), 1);
  EXPECT_EQ(count("(unknown (p a)) (unknown (p b))"), 4);
  EXPECT_EQ(count("(oneof (p a) (p b) (p c))"), 3);
  EXPECT_EQ(count("(or (p a) (p b))"), 3);
  EXPECT_EQ(count("(or (p a) (p b)) (or (not (p a)) (not (p b)))"), 2);
  EXPECT_EQ(count("(oneof (and (p a) (p b)) (p c))"), 4);  // (a&b) xor c: a b !c, or c with !(a&b)
  EXPECT_EQ(count("(p a) (oneof (p a) (p b))"), 1);        // a stated fact stays known
  EXPECT_EQ(count("(not (p a)) (or (p a) (p b))"), 1);
  EXPECT_EQ(count("(p a) (p b) (oneof (p a) (p b))"), 0);  // contradiction
  EXPECT_EQ(count("(unknown (p a)) (unknown (p b)) (unknown (p c))", 7), -1);
}

TEST(World, TooManyWorldsIsReportedNotEnumerated) {
  std::string d = "(define (domain d) (:predicates (p ?x) (q)) (:action finish :effect (q)))";
  std::string p = "(define (problem x) (:domain d) (:objects";
  for (int i = 0; i < 40; ++i) p += " o" + std::to_string(i);
  p += ") (:init";
  for (int i = 0; i < 40; ++i) p += " (unknown (p o" + std::to_string(i) + "))";
  p += ") (:goal (q)))";
  WorldModel m = WorldModel::fromPddl(d, "d.pddl", std::string_view(p), "p.pddl");
  Plan plan;
  plan.root = plan.addAction("finish", {}, plan.addDone());
  WorldCheck c = m.validate(plan);
  EXPECT_EQ(c.status, WorldCheck::Status::kTooManyWorlds) << c.str();
  EXPECT_NE(c.str().find("more than 65536"), std::string::npos) << c.str();
  EXPECT_EQ(m.countWorlds(), -1);
}

TEST(World, ConditionalEffectsAndNondetForkRuns) {
  const char* d = R"((define (domain d)
    (:predicates (lit) (switch) (stuck) (done))
    (:action toggle :effect (and (when (switch) (lit)) (when (not (switch)) (not (lit))) (nondet (stuck))))
    (:action check :observe (stuck))
    (:action finish :precondition (and (lit) (not (stuck))) :effect (done))
    (:action free :effect (not (stuck)))))";
  const char* p = "(define (problem x) (:domain d) (:init (switch)) (:goal (done)))";
  WorldModel m = WorldModel::fromPddl(d, "d.pddl", std::string_view(p), "p.pddl");
  Plan ok;
  ok.root = ok.addAction("toggle", {}, ok.addAction("free", {}, ok.addAction("finish", {}, ok.addDone())));
  WorldCheck c = m.validate(ok);
  EXPECT_TRUE(c.valid()) << c.str();
  EXPECT_EQ(c.runs, 2);  // stuck and not stuck

  Plan bad;  // finish right after toggle fails in the run where the toggle stuck
  bad.root = bad.addAction("toggle", {}, bad.addAction("finish", {}, bad.addDone()));
  c = m.validate(bad);
  ASSERT_EQ(c.status, WorldCheck::Status::kInvalid);
  EXPECT_NE(c.message.find("stuck() is true"), std::string::npos) << c.str();

  Plan sensed;  // check, then branch: free only where stuck
  int fin = sensed.addAction("finish", {}, sensed.addDone());
  int br = sensed.addBranch("stuck()", false, {{"true", sensed.addAction("free", {}, fin)}, {"false", fin}});
  sensed.root = sensed.addAction("toggle", {}, sensed.addAction("check", {}, br));
  c = m.validate(sensed);
  EXPECT_TRUE(c.valid()) << c.str();
}

TEST(World, ParseErrorsCarryLocations) {
  try {
    WorldModel::fromPddl("(define (domain d) (:predicates (p))", "d.pddl", std::string_view("(define (problem x))"),
                         "p.pddl");
    FAIL() << "no error";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.where().file, "d.pddl");
    EXPECT_EQ(e.where().line, 1);
    EXPECT_EQ(e.where().column, 1);
  }
}

}  // namespace
}  // namespace kvp::knowledge

namespace kvp::knowledge {
namespace {

TEST(WorldPlanner, PlansOverBeliefsAndItsPlansPassTheWorldCheck) {
  WorldModel m = doors();
  SearchLimits limits;
  limits.timeout_ms = 2000;
  PlanResult r = m.plan(limits);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().branches, 1);
  WorldCheck c = m.validate(r.plan);
  EXPECT_TRUE(c.valid()) << c.str() << "\n" << r.plan.toText();
}

TEST(WorldPlanner, AnUnreachableGoalIsUnsolvable) {
  const char* d = "(define (domain d) (:predicates (p) (q)) (:action a :precondition (p) :effect (q)))";
  const char* p = "(define (problem x) (:domain d) (:init (unknown (p))) (:goal (q)))";
  WorldModel m = WorldModel::fromPddl(d, "d.pddl", std::string_view(p), "p.pddl");
  PlanResult r = m.plan({});
  EXPECT_EQ(r.status, PlanStatus::kUnsolvable);  // a is never applicable in both worlds
}

// The domain and problem files of a benchmark folder holding one of each.
std::pair<std::string, std::string> domainAndProblem(const std::string& dir) {
  std::string domain, problem;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".pddl") continue;
    std::string text = readTextFile(e.path().string());
    for (char& ch : text) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    (text.find("(problem") != std::string::npos ? problem : domain) = e.path().string();
  }
  return {domain, problem};
}

// One instance of each contingent domain, planned over beliefs and checked
// in every world. Localize is beyond the knowledge level (the position is
// tracked through conditional effects on an unknown oneof), and so are
// medical's correlations; over beliefs they solve. Omelette has no plan
// that works in every world (an egg may be bad whatever is done).
TEST(WorldPlanner, OneInstanceOfEachContingentDomain) {
  struct Case {
    const char* dir;
    PlanStatus expect;
  };
  const PlanStatus kSolved = PlanStatus::kSolved;
  const Case cases[] = {
      {"CLG_benchmarks/localize3", kSolved},  {"CLG_benchmarks/localize5", kSolved},
      {"CLG_benchmarks/doors5", kSolved},     {"CLG_benchmarks/medpks010", kSolved},
      {"CLG_benchmarks/unix1", kSolved},      {"CLG_benchmarks/ebtcs-10", kSolved},
      {"CLG_benchmarks/wumpus05", kSolved},   {"CLG_benchmarks/colorballs2-2", kSolved},
      {"CLG_benchmarks/elog5", kSolved},      {"CLG_benchmarks/clog5", kSolved},
      {"contff-tests/medical-002", kSolved},  {"contff-tests/logistics-1", kSolved},
      {"contff-tests/elogistics-1", kSolved}, {"contff-tests/bts-010", kSolved},
      {"contff-tests/ebts-010", kSolved},     {"contff-tests/btnd-10", kSolved},
      {"contff-tests/ebtnd-10", kSolved},     {"contff-tests/btcs-010", kSolved},
      {"contff-tests/grid-2", kSolved},       {"contff-tests/egrid-2", kSolved},
      {"contff-tests/rovers-2", kSolved},     {"contff-tests/erovers-2", kSolved},
      {"contff-tests/blocks-3", kSolved},     {"contff-tests/medpks10", kSolved},
      {"contff-tests/unix-1", kSolved},       {"contff-tests/omlette-1", PlanStatus::kUnsolvable},
  };
  for (const auto& c : cases) {
    std::string path = testing::sharedPath(std::string("benchmarks/contingent/") + c.dir);
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found";
    SCOPED_TRACE(c.dir);
    auto [domain, problem] = domainAndProblem(path);
    auto model = std::make_shared<WorldModel>(WorldModel::load(domain, problem));
    Task task = loadTask(domain, problem);
    GroundTask ground(task.domain, task.problem);
    SearchLimits limits;
    limits.timeout_ms = 3000;
    PlanResult r = WorldPlanner(model).solve(ground, limits);
    ASSERT_EQ(r.status, c.expect) << r.stats.limit;
    if (r.status != PlanStatus::kSolved) continue;
    WorldCheck check = model->validate(r.plan);
    EXPECT_TRUE(check.valid()) << check.str();
    std::printf("  %-28s %6lld actions %5lld branches %8.1f ms; %s\n", c.dir,
                static_cast<long long>(r.plan.shape().actions), static_cast<long long>(r.plan.shape().branches),
                r.stats.time_ms, check.str().c_str());
  }
}

}  // namespace
}  // namespace kvp::knowledge
