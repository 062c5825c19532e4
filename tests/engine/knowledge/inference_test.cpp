// One test per inference rule of the knowledge state (task.h, docs/language.md).

#include <gtest/gtest.h>

#include "test_util.h"

namespace kvp::knowledge {
namespace {

using testing::Fixture;

const char* kDoors = R"(
type door, dir
predicate open(door)
predicate in(door, dir)
function code(door): dir
constant d1, d2, d3: door
constant north, south: dir
action look(?d:door) effects: add(Kw, open(?d))
action shut(?d:door) effects: add(Kf, !open(?d))
action read(?d:door) effects: add(Kv, code(?d))
)";

int atom(const GroundTask& t, const std::string& pred, const std::vector<std::string>& args) {
  std::vector<int> ids;
  for (const auto& a : args) ids.push_back(t.domain().findConstant(a));
  return t.findAtom(pred, ids);
}

TEST(Inference, R1_OneXorLiteralTrueMakesTheOthersFalse) {
  auto f = Fixture::fromText(kDoors, "problem p init: Kx(open(d1) | open(d2) | open(d3)) goal: K(open(d1))");
  const GroundTask& t = *f->ground;
  KState s = t.initial();
  std::vector<std::pair<std::string, KState>> out;
  t.branchOutcomes(s, BranchPoint{false, atom(t, "open", {"d1"})}, out);
  ASSERT_EQ(out.size(), 2u);
  const KState& yes = out[0].second;
  EXPECT_EQ(out[0].first, "true");
  EXPECT_TRUE(t.knownTrue(yes, atom(t, "open", {"d1"})));
  EXPECT_TRUE(t.knownFalse(yes, atom(t, "open", {"d2"})));
  EXPECT_TRUE(t.knownFalse(yes, atom(t, "open", {"d3"})));
  EXPECT_TRUE(yes.xors.empty());  // resolved clauses leave the state
}

TEST(Inference, R2_AllButOneFalseMakesTheLastTrue) {
  auto f =
      Fixture::fromText(kDoors, "problem p init: Kx(open(d1) | open(d2) | open(d3)), K(!open(d1)) goal: K(open(d3))");
  const GroundTask& t = *f->ground;
  std::vector<std::pair<std::string, KState>> out;
  t.branchOutcomes(t.initial(), BranchPoint{false, atom(t, "open", {"d2"})}, out);
  ASSERT_EQ(out.size(), 2u);
  const KState& no = out[1].second;
  EXPECT_EQ(out[1].first, "false");
  EXPECT_TRUE(t.knownTrue(no, atom(t, "open", {"d3"})));
  EXPECT_TRUE(t.isGoal(no));
}

TEST(Inference, R3_AllFalseIsInconsistentAndThatOutcomeIsPruned) {
  auto f = Fixture::fromText(kDoors,
                             "problem p init: Kx(open(d1) | open(d2)), K(!open(d1)), Kw(open(d2)) goal: K(open(d2))");
  const GroundTask& t = *f->ground;
  // R2 already made open(d2) true in the initial state.
  EXPECT_TRUE(t.knownTrue(t.initial(), atom(t, "open", {"d2"})));
  auto g = Fixture::fromText(kDoors,
                             "problem p init: Kx(open(d1) | open(d2)), K(!open(d1)), K(!open(d2)) goal: K(open(d2))");
  EXPECT_FALSE(g->ground->initialConsistent());
  EXPECT_EQ(plan(*g->ground, SearchKind::kBreadthFirst).status, PlanStatus::kUnsolvable);
}

TEST(Inference, R4_KnownImpliesKnownWhether) {
  auto f = Fixture::fromText(kDoors, "problem p init: K(!open(d1)) goal: Kw(open(d1)) & !Kw(open(d2))");
  const GroundTask& t = *f->ground;
  EXPECT_TRUE(t.knownWhether(t.initial(), atom(t, "open", {"d1"})));
  EXPECT_FALSE(t.knownWhether(t.initial(), atom(t, "open", {"d2"})));
  EXPECT_TRUE(t.isGoal(t.initial()));
}

TEST(Inference, R5_KnownValueImpliesKv) {
  auto f = Fixture::fromText(kDoors, "problem p init: K(code(d1) = north) goal: Kv(code(d1)) & !Kv(code(d2))");
  EXPECT_TRUE(f->ground->isGoal(f->ground->initial()));
}

TEST(Inference, R6_LcwMakesAbsentLiteralsKnownFalse) {
  auto with = Fixture::fromText(kDoors, "problem p init: K(open(d2)), LCW(open(?d)) goal: K(!open(d1)) & K(!open(d3))");
  EXPECT_TRUE(with->ground->isGoal(with->ground->initial()));
  EXPECT_TRUE(with->ground->knownTrue(with->ground->initial(), atom(*with->ground, "open", {"d2"})));
  auto without = Fixture::fromText(kDoors, "problem p init: K(open(d2)) goal: K(!open(d1))");
  EXPECT_FALSE(without->ground->isGoal(without->ground->initial()));
}

TEST(Inference, R7_KnownAtomsLeaveKwAndEqualKnowledgeHashesEqual) {
  auto f = Fixture::fromText(kDoors, "problem p init: Kw(open(d1)) goal: K(!open(d1))");
  const GroundTask& t = *f->ground;
  std::vector<std::pair<std::string, KState>> out;
  t.branchOutcomes(t.initial(), BranchPoint{false, atom(t, "open", {"d1"})}, out);
  const KState& no = out[1].second;
  // Reaching "d1 known shut" by shutting it gives the same state as sensing it shut.
  int shut = -1;
  for (int i = 0; i < static_cast<int>(t.actions().size()); ++i) {
    if (t.actionName(t.actions()[i]) == "shut(d1)") shut = i;
  }
  ASSERT_GE(shut, 0);
  KState shut_state;
  ASSERT_TRUE(t.apply(t.actions()[shut], t.initial(), shut_state));
  EXPECT_EQ(shut_state, no);
  EXPECT_EQ(shut_state.hash, no.hash);
}

TEST(Inference, KvBranchHasOneOutcomePerValue) {
  auto f = Fixture::fromText(kDoors, "problem p init: Kv(code(d1)) goal: K(code(d1) = north)");
  const GroundTask& t = *f->ground;
  std::vector<BranchPoint> points;
  t.branchPoints(t.initial(), points);
  ASSERT_EQ(points.size(), 1u);
  EXPECT_TRUE(points[0].on_value);
  std::vector<std::pair<std::string, KState>> out;
  t.branchOutcomes(t.initial(), points[0], out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].first, "north");
  EXPECT_EQ(out[1].first, "south");
  EXPECT_TRUE(t.isGoal(out[0].second));
  EXPECT_FALSE(t.isGoal(out[1].second));
  // Only the "north" world reaches the goal and nothing changes the code: unsolvable.
  EXPECT_EQ(plan(t, SearchKind::kDepthFirst).status, PlanStatus::kUnsolvable);
}

TEST(Inference, ChangingAnAtomDropsItsXorClause) {
  auto f = Fixture::fromText(kDoors, "problem p init: Kx(open(d1) | open(d2)) goal: K(!open(d1))");
  const GroundTask& t = *f->ground;
  ASSERT_EQ(t.initial().xors.size(), 1u);
  for (const auto& a : t.actions()) {
    if (t.actionName(a) != "shut(d1)") continue;
    KState next;
    ASSERT_TRUE(t.apply(a, t.initial(), next));
    EXPECT_TRUE(next.xors.empty());  // the world changed: the exclusive-or no longer holds
    EXPECT_FALSE(t.knownTrue(next, atom(t, "open", {"d2"})));
  }
}

TEST(Inference, ConditionalAndQuantifiedEffects) {
  const char* lights = R"(
type lamp
predicate on(lamp)
constant a, b, c: lamp
action toggle(?l:lamp) effects: K(on(?l)) => add(Kf, !on(?l)), K(!on(?l)) => add(Kf, on(?l))
action master() effects: forallK(?x:lamp) K(on(?x)) => add(Kf, !on(?x))
)";
  auto f = Fixture::fromText(lights, "problem p init: K(on(a)), K(!on(b)) goal: K(!on(a)) & K(on(b))");
  const GroundTask& t = *f->ground;
  PlanResult r = testing::planChecked(t, SearchKind::kBreadthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().depth, 2);
  auto g = Fixture::fromText(lights,
                             "problem p init: K(on(a)), K(on(b)), K(!on(c)) goal: K(!on(a)) & K(!on(b)) & K(!on(c))");
  PlanResult m = testing::planChecked(*g->ground, SearchKind::kBreadthFirst);
  ASSERT_EQ(m.status, PlanStatus::kSolved);
  EXPECT_EQ(m.plan.shape().depth, 1);  // the quantified effect turns both off at once
  EXPECT_EQ(m.plan.nodes[m.plan.root].action, "master");
}

}  // namespace
}  // namespace kvp::knowledge
