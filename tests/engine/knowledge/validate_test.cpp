#include <gtest/gtest.h>

#include "test_util.h"

namespace kvp::knowledge {
namespace {

using testing::Fixture;

std::unique_ptr<Fixture> bartender1() {
  return Fixture::fromFiles(testing::sourcePath("models/domains/bartender-symbolic/domain.kvp"),
                            testing::sourcePath("models/domains/bartender-symbolic/p01.kvp"));
}

Plan solved(const GroundTask& t) {
  PlanResult r = plan(t, SearchKind::kBreadthFirst);
  EXPECT_EQ(r.status, PlanStatus::kSolved);
  return r.plan;
}

int findNode(const Plan& p, const std::string& action, const std::string& first_arg = "") {
  for (int i = 0; i < static_cast<int>(p.nodes.size()); ++i) {
    if (p.nodes[i].action == action && (first_arg.empty() || p.nodes[i].args[0] == first_arg)) return i;
  }
  return -1;
}

TEST(Validator, AcceptsThePlanFoundAndItsJsonRoundTrip) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  PlanCheck c = validatePlan(*f->ground, p);
  EXPECT_TRUE(c.valid) << c.str();
  EXPECT_EQ(c.leaves, 2);
  Plan back = Plan::fromJson(p.toJson().dump());
  EXPECT_EQ(back.toJson(), p.toJson());
  EXPECT_TRUE(validatePlan(*f->ground, back).valid);
}

TEST(Validator, CatchesAViolatedPrecondition) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  int hand = findNode(p, "pickUp", "robotleft");
  ASSERT_GE(hand, 0);
  p.nodes[hand].args[0] = "robotright";  // the right arm cannot reach the far left
  PlanCheck c = validatePlan(*f->ground, p);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.node, hand);
  EXPECT_NE(c.message.find("precondition of pickUp(robotright, bottle0, l0)"), std::string::npos) << c.str();
  EXPECT_NE(c.path.find("isEmptyBottle(bottle0)=true"), std::string::npos) << c.path;
}

TEST(Validator, CatchesAMissingSensingAction) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  ASSERT_EQ(p.nodes[p.root].action, "senseIfEmpty");
  p.root = p.nodes[p.root].next;  // branch without having sensed
  PlanCheck c = validatePlan(*f->ground, p);
  EXPECT_FALSE(c.valid);
  EXPECT_NE(c.message.find("not known-whether"), std::string::npos) << c.str();
}

TEST(Validator, CatchesAWrongBranch) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  for (auto& n : p.nodes) {
    if (n.kind != PlanNode::Kind::kBranch) continue;
    std::swap(n.on[0].second, n.on[1].second);  // full bottle into the dishwasher, empty one left standing
  }
  PlanCheck c = validatePlan(*f->ground, p);
  EXPECT_FALSE(c.valid);
}

TEST(Validator, CatchesAMissingOutcomeAndAGoalNotReached) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  Plan missing = p;
  for (auto& n : missing.nodes) {
    if (n.kind == PlanNode::Kind::kBranch) n.on.pop_back();
  }
  PlanCheck c = validatePlan(*f->ground, missing);
  EXPECT_FALSE(c.valid);
  EXPECT_NE(c.message.find("no branch for the outcome"), std::string::npos) << c.str();

  Plan early = p;
  int put = findNode(early, "putDown");
  ASSERT_GE(put, 0);
  early.nodes[put] = PlanNode{};  // stop after the hand-off, before the dishwasher
  PlanCheck g = validatePlan(*f->ground, early);
  EXPECT_FALSE(g.valid);
  EXPECT_NE(g.message.find("goal"), std::string::npos) << g.str();
}

TEST(Validator, RejectsUnknownNamesWithoutCrashing) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  p.nodes[p.root].action = "teleport";
  EXPECT_NE(validatePlan(*f->ground, p).message.find("unknown action 'teleport'"), std::string::npos);
  p.nodes[p.root].action = "senseIfEmpty";
  p.nodes[p.root].args = {"bottle9", "l0"};
  EXPECT_NE(validatePlan(*f->ground, p).message.find("unknown constant 'bottle9'"), std::string::npos);
  p.nodes[p.root].args = {"bottle0"};
  EXPECT_NE(validatePlan(*f->ground, p).message.find("takes 2 argument(s)"), std::string::npos);
}

TEST(Validator, RejectsCyclesAndDanglingEdgesOfAPlanBuiltInCode) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  Plan cyclic = p;
  int last = -1;
  for (int i = 0; i < static_cast<int>(cyclic.nodes.size()); ++i) {
    if (cyclic.nodes[i].kind == PlanNode::Kind::kAction &&
        cyclic.nodes[cyclic.nodes[i].next].kind == PlanNode::Kind::kDone) {
      last = i;
    }
  }
  ASSERT_GE(last, 0);
  cyclic.nodes[last].next = cyclic.root;  // back to the start instead of done
  PlanCheck c = validatePlan(*f->ground, cyclic);
  EXPECT_FALSE(c.valid);
  EXPECT_NE(c.message.find("cycle"), std::string::npos) << c.str();
  Plan dangling = p;
  dangling.nodes[last].next = 999;
  c = validatePlan(*f->ground, dangling);
  EXPECT_FALSE(c.valid);
  EXPECT_NE(c.message.find("refers to node 999"), std::string::npos) << c.str();
}

TEST(Validator, RejectsABranchWithNoPossibleOutcome) {
  // n's value type has no constants: sensing it cannot tell anything, and a
  // branch on it reaches no leaf, so it cannot reach the goal either.
  auto f = Fixture::fromText(R"(
domain vacuous
type num
predicate done()
function n(): num
action senseN()
preconds: !Kv(n())
effects: add(Kv, n())
action finish()
preconds: K(!done())
effects: add(Kf, done())
problem p for vacuous
init: K(!done())
goal: K(done())
)");
  Plan p;
  int on = p.addBranch("n", true, {});
  p.root = p.addAction("senseN", {}, on);
  PlanCheck c = validatePlan(*f->ground, p);
  EXPECT_FALSE(c.valid);
  EXPECT_NE(c.message.find("no possible outcome"), std::string::npos) << c.str();
}

TEST(PlanJson, ErrorsNameTheJsonPath) {
  auto err = [](const std::string& text) {
    try {
      Plan::fromJson(text, "plan.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(err("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(err(R"({"root": 0})").find("nodes: expected an array"), std::string::npos);
  EXPECT_NE(err(R"({"root": 0, "nodes": [{"action": "a", "next": 7}]})").find("nodes[0].next: refers to node 7"),
            std::string::npos);
  EXPECT_NE(err(R"({"root": 0, "nodes": [{"action": "a", "next": 0}]})").find("cycle"), std::string::npos);
  EXPECT_NE(err(R"J({"root": 0, "nodes": [{"branch": "p(a)", "on": {"true": "x"}}]})J").find("nodes[0].on.true"),
            std::string::npos);
  EXPECT_NE(err(R"({"root": 0, "nodes": [{"what": 1}]})").find("nodes[0]: expected an action"), std::string::npos);
  // A whole `kvp plan --format json` response is accepted too.
  Plan p = Plan::fromJson(R"({"status": "solved", "plan": {"root": 0, "nodes": [{"done": true}]}})");
  EXPECT_EQ(p.nodes.size(), 1u);
}

TEST(PlanOutput, TextAndDotShowTheTree) {
  auto f = bartender1();
  Plan p = solved(*f->ground);
  std::string text = p.toText();
  EXPECT_EQ(text.rfind("senseIfEmpty(bottle0, l0)", 0), 0u) << text;
  EXPECT_NE(text.find("branch isEmptyBottle(bottle0)"), std::string::npos);
  EXPECT_NE(text.find("  true:"), std::string::npos);
  std::string dot = p.toDot();
  EXPECT_EQ(dot.rfind("digraph plan {", 0), 0u);
  EXPECT_NE(dot.find("[label=\"true\"]"), std::string::npos);
}

// Costs: the worst branch and the expected cost, a shared subplan counted
// in each of its uses; compacted keeps what the root reaches, in order.
TEST(PlanCost, WorstAndExpectedOverTheOutcomes) {
  Plan p;
  const int done = p.addDone();
  const int tail = p.addAction("c", {}, done);  // shared by both outcomes, costs 4
  const int on_true = p.addAction("t", {}, tail);
  const int on_false = p.addAction("f1", {}, p.addAction("f2", {}, tail));
  const int branch = p.addBranch("isEmptyBottle(b)", false, {{"true", on_true}, {"false", on_false}});
  p.root = p.addAction("a", {}, branch);
  p.addAction("unreached", {}, done);
  auto cost = [&](int node) {
    const std::string& a = p.nodes[static_cast<std::size_t>(node)].action;
    return a == "a" ? 1.0 : a == "t" ? 2.0 : a == "c" ? 4.0 : a == "unreached" ? 100.0 : 3.0;
  };
  // true: 1 + 2 + 4 = 7; false: 1 + 3 + 3 + 4 = 11.
  PlanCost uniform = p.cost(cost);
  EXPECT_DOUBLE_EQ(uniform.worst, 11.0);
  EXPECT_DOUBLE_EQ(uniform.expected, 9.0);
  PlanCost likely_true = p.cost(cost, [](int, const std::string& label) { return label == "true" ? 0.75 : 0.25; });
  EXPECT_DOUBLE_EQ(likely_true.worst, 11.0);
  EXPECT_DOUBLE_EQ(likely_true.expected, 0.75 * 7 + 0.25 * 11);
  // Chances that sum to 0 count as equally likely; unnormalised ones are normalised.
  EXPECT_DOUBLE_EQ(p.cost(cost, [](int, const std::string&) { return 0.0; }).expected, 9.0);
  EXPECT_DOUBLE_EQ(p.cost(cost, [](int, const std::string& l) { return l == "true" ? 3.0 : 1.0; }).expected,
                   0.75 * 7 + 0.25 * 11);
  EXPECT_DOUBLE_EQ(Plan().cost(cost).worst, 0.0);

  Plan c = p.compacted();
  EXPECT_EQ(c.nodes.size(), p.nodes.size() - 1);  // "unreached" is gone
  EXPECT_EQ(c.toText(), p.toText());
  auto by_name = [&](int node) {
    const std::string& a = c.nodes[static_cast<std::size_t>(node)].action;
    return a == "a" ? 1.0 : a == "t" ? 2.0 : a == "c" ? 4.0 : 3.0;
  };
  EXPECT_DOUBLE_EQ(c.cost(by_name).worst, 11.0);
  EXPECT_DOUBLE_EQ(c.cost(by_name).expected, 9.0);
  const PlanNode& top = c.nodes[static_cast<std::size_t>(c.root)];
  ASSERT_EQ(top.kind, PlanNode::Kind::kAction);
  EXPECT_EQ(top.action, "a");
}

}  // namespace
}  // namespace kvp::knowledge
