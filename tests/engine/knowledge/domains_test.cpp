// Every domain in models/domains with its expected status and (bfs) depth,
// from models/domains/expected.json; every plan goes through the validator.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "test_util.h"

namespace kvp::knowledge {
namespace {

struct Expected {
  std::string domain, problem, status;
  int bfs_depth = -1, dfs_depth = -1;
  bool bfs_in_tests = true;  // false: too slow for the unit tests, checked with dfs
};

std::vector<Expected> loadExpected() {
  std::vector<Expected> out;
  std::ifstream in(testing::sourcePath("models/domains/expected.json"));
  if (!in) return out;
  nlohmann::json j = nlohmann::json::parse(in);
  for (const auto& e : j) {
    Expected x;
    x.domain = e.at("domain").get<std::string>();
    x.problem = e.contains("problem") && e["problem"].is_string() ? e["problem"].get<std::string>() : "";
    x.status = e.at("status").get<std::string>();
    if (e.contains("bfs_depth") && e["bfs_depth"].is_number()) x.bfs_depth = e["bfs_depth"].get<int>();
    if (e.contains("dfs_depth") && e["dfs_depth"].is_number()) x.dfs_depth = e["dfs_depth"].get<int>();
    if (e.contains("bfs_in_tests")) x.bfs_in_tests = e["bfs_in_tests"].get<bool>();
    out.push_back(x);
  }
  return out;
}

TEST(Domains, AtLeastTenWithExpectations) {
  auto all = loadExpected();
  std::set<std::string> domains;
  for (const auto& e : all) domains.insert(e.domain);
  EXPECT_GE(domains.size(), 10u);
}

TEST(Domains, EachProblemHasItsExpectedStatusAndDepth) {
  auto all = loadExpected();
  ASSERT_FALSE(all.empty()) << "models/domains/expected.json is missing or empty";
  for (const auto& e : all) {
    SCOPED_TRACE(e.domain + " " + e.problem);
    auto f = testing::Fixture::fromFiles(testing::sourcePath(e.domain),
                                         e.problem.empty() ? "" : testing::sourcePath(e.problem));
    SearchLimits limits;
    limits.max_nodes = 200'000;
    if (e.bfs_in_tests && (e.bfs_depth >= 0 || e.dfs_depth < 0)) {
      PlanResult bfs = testing::planChecked(*f->ground, SearchKind::kBreadthFirst, limits);
      EXPECT_EQ(toString(bfs.status), e.status);
      if (e.bfs_depth >= 0) {
        EXPECT_EQ(bfs.plan.shape().depth, e.bfs_depth);
      }
    }
    PlanResult dfs = testing::planChecked(*f->ground, SearchKind::kDepthFirst, limits);
    EXPECT_EQ(toString(dfs.status), e.status);
    if (e.dfs_depth >= 0) {
      EXPECT_EQ(dfs.plan.shape().depth, e.dfs_depth);
    }
    if (e.bfs_depth >= 0 && dfs.status == PlanStatus::kSolved) {
      EXPECT_GE(dfs.plan.shape().depth, e.bfs_depth);
    }
  }
}

}  // namespace
}  // namespace kvp::knowledge
