// Shared subplans: footprints, the searches' sharing between states that
// agree on a subplan's footprint, the validator's replay of shared
// subplans, and the text output of a plan that is a graph.

#include <gtest/gtest.h>

#include <filesystem>

#include "knowledge/pddl.h"
#include "knowledge/world.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

using testing::Fixture;

// Sensing p decides how to get ready; what happens after (sensing q) does
// not look at p again, so both p-branches can end in the same subplan.
constexpr const char* kTwoSensings = R"(
domain twosensings
predicate p()
predicate q()
predicate ready()
predicate done()

action senseP()
preconds: !Kw(p())
effects: add(Kw, p())

action prepA()
preconds: K(p())
effects: add(Kf, ready())

action prepB()
preconds: K(!p())
effects: add(Kf, ready())

action senseQ()
preconds: K(ready()) & !Kw(q())
effects: add(Kw, q())

action finA()
preconds: K(ready()) & K(q())
effects: add(Kf, done())

action finB()
preconds: K(ready()) & K(!q())
effects: add(Kf, done())

problem p1 for twosensings
init: K(!ready()), K(!done())
goal: K(done())
)";

int count(const Plan& p, const std::string& action) {
  int n = 0;
  for (const auto& node : p.nodes) n += node.kind == PlanNode::Kind::kAction && node.action == action;
  return n;
}

KState after(const GroundTask& t, const KState& s, const std::string& action) {
  int a = t.findGroundAction(action, {});
  EXPECT_GE(a, 0) << action;
  KState out;
  EXPECT_TRUE(t.apply(t.actions()[a], s, out));
  return out;
}

TEST(Footprint, StatesAgreeOnWhatTheFootprintHoldsOnly) {
  auto f = Fixture::fromText(kTwoSensings);
  const GroundTask& t = *f->ground;
  const int p = t.findAtom("p", {}), q = t.findAtom("q", {}), ready = t.findAtom("ready", {});
  ASSERT_GE(p, 0);
  // Two states that differ in p only: p known true, p known false.
  std::vector<std::pair<std::string, KState>> outcomes;
  t.branchOutcomes(after(t, t.initial(), "senseP"), BranchPoint{false, p}, outcomes);
  ASSERT_EQ(outcomes.size(), 2u);
  const KState& pt = outcomes[0].second;
  const KState& pf = outcomes[1].second;
  Footprint fin = t.emptyFootprint();
  t.touch(t.actions()[t.findGroundAction("finA", {})], fin);
  t.touchGoal(fin);
  EXPECT_TRUE(t.agreeOn(pt, pf, fin));  // finA looks at ready and q, not at p
  Footprint prep = fin;
  t.touch(t.actions()[t.findGroundAction("prepA", {})], prep);
  EXPECT_FALSE(t.agreeOn(pt, pf, prep));  // prepA needs p
  // Knowing q, or knowing whether q, is part of what finA sees.
  KState sensed = after(t, after(t, pt, "prepA"), "senseQ");
  EXPECT_FALSE(t.agreeOn(after(t, pt, "prepA"), sensed, fin));
  Footprint ready_only = t.emptyFootprint();
  t.touch(BranchPoint{false, ready}, ready_only);
  EXPECT_TRUE(t.agreeOn(after(t, pt, "prepA"), sensed, ready_only));
  (void)q;
}

TEST(Footprint, ClosesOverClausesAndLcw) {
  // oneof(a, b, c): touching a brings in b and c; LCW over at(?) links every at.
  auto f = Fixture::fromText(R"(
domain closure
type cell
predicate at(cell)
predicate open(cell)
action look(?c:cell)
preconds: !Kw(open(?c))
effects: add(Kw, open(?c))
action go(?c:cell, ?d:cell)
preconds: K(at(?c)) & K(open(?d))
effects: del(Kf, at(?c)), add(Kf, at(?d))
problem p for closure
objects: a, b, c, d: cell
init: Kx(open(a) | open(b) | open(c)), K(at(a)), LCW(at(?c))
goal: K(at(d))
)");
  const GroundTask& t = *f->ground;
  Footprint fp = t.emptyFootprint();
  t.touch(BranchPoint{false, t.findAtom("open", {t.domain().findConstant("a")})}, fp);
  auto in = [&](const char* pred, const char* c) {
    int atom = t.findAtom(pred, {t.domain().findConstant(c)});
    if (atom < 0) {
      ADD_FAILURE() << pred << "(" << c << ") is not an atom of the task";
      return false;
    }
    return ((fp.atoms[static_cast<std::size_t>(atom) >> 6] >> (atom & 63)) & 1u) != 0;
  };
  EXPECT_TRUE(in("open", "a"));
  EXPECT_TRUE(in("open", "b"));
  EXPECT_TRUE(in("open", "c"));
  EXPECT_FALSE(in("open", "d"));
  EXPECT_FALSE(in("at", "b"));
  t.touchGoal(fp);
  EXPECT_TRUE(in("at", "b"));  // through the LCW pattern at(?)
  EXPECT_TRUE(in("at", "d"));
}

TEST(SharedSubplans, BranchesThatForgetWhatTheySensedShareTheirTail) {
  auto f = Fixture::fromText(kTwoSensings);
  for (SearchKind kind : {SearchKind::kDepthFirst, SearchKind::kBreadthFirst}) {
    SCOPED_TRACE(toString(kind));
    PlanResult r = testing::planChecked(*f->ground, kind);
    ASSERT_EQ(r.status, PlanStatus::kSolved);
    EXPECT_EQ(r.plan.shape().leaves, 4);  // read as a tree: p and q, both ways
    EXPECT_EQ(count(r.plan, "finA"), 1) << r.plan.toText();
    EXPECT_EQ(count(r.plan, "finB"), 1) << r.plan.toText();
    EXPECT_EQ(count(r.plan, "senseQ"), 2) << r.plan.toText();  // after prepA, and after prepB
    EXPECT_GE(r.stats.shared, 2);
    PlanCheck c = validatePlan(*f->ground, r.plan);
    EXPECT_TRUE(c.valid) << c.str();
    EXPECT_EQ(c.leaves, 4);
    // Printed once, then referred to.
    const std::string text = r.plan.toText();
    EXPECT_NE(text.find("subplan "), std::string::npos) << text;
    EXPECT_NE(text.find("continue as subplan "), std::string::npos) << text;
    EXPECT_EQ(text.find("finA()"), text.rfind("finA()")) << text;
  }
}

TEST(SharedSubplans, TheValidatorReplaysASharedSubplanWhereItsFootprintDiffers) {
  auto f = Fixture::fromText(kTwoSensings);
  // senseP; on both outcomes the same prepA: right for p, wrong for !p.
  Plan bad;
  int done = bad.addDone();
  int fin_a = bad.addAction("finA", {}, done);
  int fin_b = bad.addAction("finB", {}, done);
  int on_q = bad.addBranch("q", false, {{"true", fin_a}, {"false", fin_b}});
  int sense_q = bad.addAction("senseQ", {}, on_q);
  int prep_a = bad.addAction("prepA", {}, sense_q);
  int on_p = bad.addBranch("p", false, {{"true", prep_a}, {"false", prep_a}});
  bad.root = bad.addAction("senseP", {}, on_p);
  PlanCheck c = validatePlan(*f->ground, bad);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.node, prep_a);
  EXPECT_NE(c.path.find("p=false"), std::string::npos) << c.str();
  // With prepB on the false side, the shared tail after it is valid.
  Plan good = bad;
  int prep_b = good.addAction("prepB", {}, sense_q);
  good.nodes[static_cast<std::size_t>(on_p)].on[1].second = prep_b;
  c = validatePlan(*f->ground, good);
  EXPECT_TRUE(c.valid) << c.str();
  EXPECT_EQ(c.leaves, 4);
  // A shared subplan whose second use is wrong: finA on q=false.
  Plan wrong = good;
  wrong.nodes[static_cast<std::size_t>(on_q)].on[1].second = fin_a;
  c = validatePlan(*f->ground, wrong);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.node, fin_a);
  EXPECT_NE(c.path.find("q=false"), std::string::npos) << c.str();
}

std::string doorsDir(int n) {
  return testing::sharedPath("benchmarks/contingent/CLG_benchmarks/doors" + std::to_string(n));
}

// doors-n: (n-1)/2 walls, each with one open door of n, found by walking
// along the wall and looking. Read as a tree a plan has n^((n-1)/2)
// leaves; which door of a wall passed was open never matters again.
TEST(SharedSubplans, DoorsPlansGrowWithTheWallsNotWithTheirCombinations) {
  if (!std::filesystem::exists(doorsDir(9))) GTEST_SKIP() << doorsDir(9) << " not found";
  for (int n : {9, 11, 15}) {
    SCOPED_TRACE("doors" + std::to_string(n));
    const std::string dir = doorsDir(n);
    const std::string domain = dir + "/ddoors-" + std::to_string(n) + ".pddl";
    const std::string problem = dir + "/pdoors-" + std::to_string(n) + ".pddl";
    Task task = loadTask(domain, problem);
    GroundTask ground(task.domain, task.problem);
    SearchLimits limits;
    limits.timeout_ms = 20'000;
    PlanResult r = testing::planChecked(ground, SearchKind::kDepthFirst, limits);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << r.stats.limit;
    std::int64_t leaves = 1;
    for (int wall = 0; wall < (n - 1) / 2; ++wall) leaves *= n;
    EXPECT_EQ(r.plan.shape().leaves, leaves);
    EXPECT_LT(static_cast<std::int64_t>(r.plan.nodes.size()), 400 * n * n) << "not shared";
    if (n <= 11) {
      WorldLimits wl;
      wl.max_worlds = std::int64_t{1} << 18;
      WorldCheck w = WorldModel::load(domain, problem).validate(r.plan, wl);
      EXPECT_TRUE(w.valid()) << w.str();
      EXPECT_EQ(w.worlds, leaves);
    }
    std::printf("  doors%-3d %6zu plan nodes for %lld leaves, %lld expanded, %lld shared, %.1f ms\n", n,
                r.plan.nodes.size(), static_cast<long long>(leaves), static_cast<long long>(r.stats.expanded),
                static_cast<long long>(r.stats.shared), r.stats.time_ms);
  }
}

}  // namespace
}  // namespace kvp::knowledge
