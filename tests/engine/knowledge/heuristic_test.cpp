// The relaxed-plan heuristic (knowledge/heuristics/relaxed_plan.h): the
// cheapest-first propagation gives what the reference gives (every operator
// again until nothing changes): the same estimate and the same helpful
// actions, in states along random walks of the test domains, the contingent
// benchmarks' translations and the bartender domain with a function per arm.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "heuristic_check.h"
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

}  // namespace
}  // namespace kvp::knowledge
