// The relaxed-plan heuristic (knowledge/heuristics/relaxed_plan.h): the
// cheapest-first propagation gives what the reference gives (every operator
// again until nothing changes) in states along random walks of the test
// domains, the contingent benchmarks' translations and a generated bar
// (session_test); and three cases where a propagation can go wrong: an
// extern that answers otherwise later, an exclusive-or rule that would
// achieve a fact through a cycle of free steps, and costs that double at
// each step of a chain.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "heuristic_check.h"
#include "knowledge/extern.h"
#include "knowledge/parser.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

struct Instance {
  std::string domain, problem;
  bool finite = true;  // some state on the walks has a finite estimate (false: none needs to)
};

TEST(RelaxedPlan, CheapestFirstGivesWhatEveryOperatorAgainGivesOnTheTestDomains) {
  const std::vector<Instance> instances = {
      {"bartender-symbolic", "p02.kvp"},
      {"bartender-symbolic", "p05.kvp"},
      {"bartender-symbolic", "p08.kvp"},
      {"coin", "p03.kvp"},
      {"coin", "p02.kvp", false},
      {"doors", "p02.kvp"},
      {"doors", "p03.kvp", false},
      {"kitchen", "p02.kvp"},
      {"kitchen", "p03.kvp", false},
      {"lights", "p03.kvp"},
      {"medicate", "p02.kvp"},
      {"medicate", "p03.kvp", false},
      {"safe", "p02.kvp"},
      {"sorting", "p02.kvp"},
      {"unix", "p02.kvp"},
  };
  for (const Instance& in : instances) {
    const std::string dir = testing::sourcePath("models/domains/" + in.domain);
    if (!std::filesystem::exists(dir + "/" + in.problem)) {
      ADD_FAILURE() << dir << "/" << in.problem << " not found";
      continue;
    }
    auto f = testing::Fixture::fromFiles(dir + "/domain.kvp", dir + "/" + in.problem);
    testing::compareOnWalks(*f->ground, in.domain + "/" + in.problem, 12, 40, in.finite);
  }
}

// PDDL translations: disjunctions, exclusive-or clauses (free operators),
// conditional effects.
TEST(RelaxedPlan, CheapestFirstGivesWhatEveryOperatorAgainGivesOnContingentBenchmarks) {
  const std::vector<Instance> instances = {
      {"CLG_benchmarks/doors5", ""},   {"CLG_benchmarks/colorballs3-2", ""},
      {"CLG_benchmarks/unix2", ""},    {"CLG_benchmarks/localize3", "", false},
      {"CLG_benchmarks/ebtcs-10", ""}, {"contff-tests/btcs-030", ""},
      {"contff-tests/blocks-3", ""},   {"contff-tests/medical-003", ""},
      {"CLG_benchmarks/wumpus05", ""}, {"CLG_benchmarks/medpks010", ""},
      {"contff-tests/grid-2", ""},     {"contff-tests/logistics-1", ""},
      {"CLG_benchmarks/clog5", ""},
  };
  int run = 0;
  for (const Instance& in : instances) {
    const std::string dir = testing::sharedPath("benchmarks/contingent/" + in.domain);
    if (!std::filesystem::exists(dir)) continue;
    std::string domain, problem;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() != ".pddl") continue;
      const std::string text = readTextFile(e.path().string());
      (text.find("(problem") != std::string::npos || text.find("(PROBLEM") != std::string::npos ? problem : domain) =
          e.path().string();
    }
    if (domain.empty() || problem.empty()) continue;
    auto f = testing::Fixture::fromFiles(domain, problem);
    testing::compareOnWalks(*f->ground, in.domain, 6, 30, in.finite);
    ++run;
  }
  if (run == 0) GTEST_SKIP() << "no contingent benchmarks under " << testing::sharedPath("benchmarks/contingent");
  EXPECT_GE(run, 6);
}

// An uncached extern may answer otherwise each time it is asked: a call
// that said no in the first state evaluated is asked again in the next.
TEST(RelaxedPlan, AnUncachedExternIsAskedAgainInEachState) {
  struct Toggle : ExternRegistry {
    bool answer = false;
    bool provides(const std::string& name, std::size_t) const override { return name == "armFree"; }
    bool evaluate(const std::string&, const std::vector<std::string>&) override { return answer; }
  } externs;
  const Task task = parseTask(R"(
domain dial
type arm
predicate open()
extern uncached armFree(arm)
action dial(?a:arm)
preconds: K(extern(armFree(?a)))
effects: add(Kf, open())
goal: K(open())
)",
                              "dial.kvp", std::string_view("problem p for dial\nobjects: a1: arm\n"), "p.kvp");
  const GroundTask ground(task.domain, task.problem, &externs);
  for (auto propagation :
       {RelaxedPlanHeuristic::Propagation::kCheapestFirst, RelaxedPlanHeuristic::Propagation::kSweep}) {
    RelaxedPlanHeuristic h(ground, propagation);
    externs.answer = false;
    EXPECT_EQ(h.evaluate(ground.initial()), RelaxedPlanHeuristic::kDeadEnd);
    externs.answer = true;
    EXPECT_EQ(h.evaluate(ground.initial()), 1);
    EXPECT_TRUE(h.preferred(0));
  }
}

// Exactly one of a and b holds; sensing a tells which. K(a) is derived from
// knowing whether a, and the rule "not b, so a" offers it back at the same
// cost (nothing): the relaxed plan still senses, and says so.
TEST(RelaxedPlan, AFactIsNotAchievedThroughACycleOfFreeSteps) {
  auto f =
      testing::Fixture::fromText(R"(
domain xor
type thing
predicate a(thing)
predicate b(thing)
action sense(?t:thing)
preconds: !Kw(a(?t))
effects: add(Kw, a(?t))
)",
                                 "problem p for xor\nobjects: t1: thing\ninit: Kx(a(t1) | b(t1))\ngoal: K(a(t1))\n");
  for (auto propagation :
       {RelaxedPlanHeuristic::Propagation::kCheapestFirst, RelaxedPlanHeuristic::Propagation::kSweep}) {
    RelaxedPlanHeuristic h(*f->ground, propagation);
    EXPECT_EQ(h.evaluate(f->ground->initial()), 1);
    bool sense = false;
    for (int a = 0; a < static_cast<int>(f->ground->actions().size()); ++a)
      sense |= h.preferred(a) && f->ground->actionName(f->ground->actions()[a]) == "sense(t1)";
    EXPECT_TRUE(sense);
  }
}

// Each step of the chain needs both facts of the step before, so relaxed
// costs (sums) double at each step: 2^36 at the end of a 36-step chain,
// more than an int holds. The cheapest-first propagation must not allot
// anything by the size of a cost, and a sum that overflows stays finite.
TEST(RelaxedPlan, CostsThatDoubleAlongAChainAreHandled) {
  std::string domain = "domain chain\n", goal;
  const int steps = 36;
  for (int k = 0; k <= steps; ++k)
    domain += "predicate p" + std::to_string(k) + "()\npredicate q" + std::to_string(k) + "()\n";
  for (int k = 1; k <= steps; ++k) {
    const std::string before = std::to_string(k - 1), here = std::to_string(k);
    for (const char* side : {"p", "q"})
      domain += std::string("action ") + side + here + "()\npreconds: K(p" + before + "()) & K(q" + before +
                "())\neffects: add(Kf, " + side + here + "())\n";
  }
  domain += "goal: K(p" + std::to_string(steps) + "())\n";
  auto f = testing::Fixture::fromText(domain, "problem p for chain\ninit: K(p0()), K(q0())\n");
  RelaxedPlanHeuristic h(*f->ground);
  EXPECT_EQ(h.evaluate(f->ground->initial()), 2 * steps - 1);  // every p and q but the last q
  EXPECT_EQ(h.evaluate(f->ground->initial()), 2 * steps - 1);
}

}  // namespace
}  // namespace kvp::knowledge
