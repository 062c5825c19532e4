// The HTML page of a Solution (report_html.h): one element per action node
// of the plan, shared subplans drawn once and linked from their other
// uses, every text escaped, nothing loaded from elsewhere.

#include <gtest/gtest.h>

#include <regex>
#include <set>

#include "knowledge/report_html.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

// The action nodes the plan reaches from its root.
std::set<int> actionNodes(const Plan& plan) {
  std::set<int> seen, actions;
  std::vector<int> stack{plan.root};
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    if (n < 0 || !seen.insert(n).second) continue;
    const PlanNode& p = plan.nodes.at(static_cast<std::size_t>(n));
    if (p.kind == PlanNode::Kind::kAction) {
      actions.insert(n);
      stack.push_back(p.next);
    }
    for (const auto& [label, child] : p.on) stack.push_back(child);
  }
  return actions;
}

// Paths are absolute.
Solution solved(const std::string& domain, const std::string& problem) {
  auto f = testing::Fixture::fromFiles(domain, problem);
  SolveOptions o;
  o.search = SearchKind::kDepthFirst;
  return solveTask(f->task, &f->externs, o);
}

const std::string kDoors = testing::sharedPath("benchmarks/contingent/CLG_benchmarks/doors5/");

TEST(ReportHtml, EveryActionNodeOnceSharedSubplansLinkedNothingFromElsewhere) {
  for (const auto& [domain, problem] : std::vector<std::pair<std::string, std::string>>{
           {testing::sourcePath("models/domains/bartender-symbolic/domain.kvp"),
            testing::sourcePath("models/domains/bartender-symbolic/p04.kvp")},
           {testing::sourcePath("models/domains/doors/domain.kvp"),
            testing::sourcePath("models/domains/doors/p02.kvp")},
           {kDoors + "ddoors-5.pddl", kDoors + "pdoors-5.pddl"}}) {
    SCOPED_TRACE(problem);
    const Solution s = solved(domain, problem);
    ASSERT_EQ(s.result.status, PlanStatus::kSolved);
    HtmlPage page;
    page.title = "a <plan> & \"more\"";
    page.facts.emplace_back("motion time", "1 < 2");
    const std::string html = toHtml(s, page);
    EXPECT_EQ(count(html, "class=\"action\""), static_cast<int>(actionNodes(s.result.plan).size()));
    // Every link to a shared subplan points at a node drawn with that id.
    static const std::regex link(R"re(href="#(n\d+)")re");
    for (auto it = std::sregex_iterator(html.begin(), html.end(), link); it != std::sregex_iterator(); ++it)
      EXPECT_EQ(count(html, "id=\"" + (*it)[1].str() + "\""), 1) << (*it)[1].str();
    EXPECT_NE(html.find("a &lt;plan&gt; &amp; &quot;more&quot;"), std::string::npos);
    EXPECT_NE(html.find("1 &lt; 2"), std::string::npos);
    EXPECT_EQ(html.find("<plan>"), std::string::npos);
    EXPECT_EQ(html.find("src="), std::string::npos);
    EXPECT_EQ(html.find("http"), std::string::npos);
    EXPECT_NE(html.find("<svg"), std::string::npos);  // the timing chart
    EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);
  }
}

TEST(ReportHtml, APlanWithManySharedUsesLinksThem) {
  // doors5: the same subplan follows many outcomes (16 shared).
  const Solution s = solved(kDoors + "ddoors-5.pddl", kDoors + "pdoors-5.pddl");
  ASSERT_EQ(s.result.status, PlanStatus::kSolved);
  const std::string html = toHtml(s);
  ASSERT_GT(s.result.plan.shape().leaves, 1);
  EXPECT_GT(count(html, "class=\"shared\""), 0) << html;
}

TEST(ReportHtml, NoPlanSaysSo) {
  Solution s;
  s.result.status = PlanStatus::kUnsolvable;
  const std::string html = toHtml(s);
  EXPECT_NE(html.find("No plan: unsolvable."), std::string::npos);
  EXPECT_EQ(count(html, "class=\"action\""), 0);
}

}  // namespace
}  // namespace kvp::knowledge
