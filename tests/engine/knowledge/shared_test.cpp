// Shared subplans: footprints, the searches' sharing between states that
// agree on a subplan's footprint, the validator's replay of shared
// subplans, and the text output of a plan that is a graph.

#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <unordered_set>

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
  t.touch(t.actions()[t.findGroundAction("go", {t.domain().findConstant("a"), t.domain().findConstant("b")})], fp);
  EXPECT_TRUE(in("at", "c"));  // through the LCW pattern at(?)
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

// Each item is sensed, then shipped if big or kept if not; the goal wants
// every item handled one way or the other.
constexpr const char* kTwoJobs = R"(
domain twojobs
type item
predicate big(item)
predicate shipped(item)
predicate kept(item)

action look(?i:item)
preconds: !Kw(big(?i))
effects: add(Kw, big(?i))

action ship(?i:item)
preconds: K(big(?i)) & K(!shipped(?i))
effects: add(Kf, shipped(?i))

action keep(?i:item)
preconds: K(!big(?i)) & K(!kept(?i))
effects: add(Kf, kept(?i))

goal: forallK(?i:item) (K(shipped(?i)) | K(kept(?i)))

problem p1 for twojobs
objects: a, b: item
init: K(!shipped(a)), K(!shipped(b)), K(!kept(a)), K(!kept(b))
)";

TEST(SharedSubplans, AGoalConjunctTheSubplanNeverTouchesNeedOnlyHold) {
  auto f = Fixture::fromText(kTwoJobs);
  const GroundTask& t = *f->ground;
  PlanResult r = testing::planChecked(t, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().leaves, 4);
  // Whichever way the first item went, its conjunct holds and the second
  // item's subplans are shared: each action on it appears once.
  const std::string text = r.plan.toText();
  const std::string second = text.find("look(a)") < text.find("look(b)") ? "b" : "a";
  EXPECT_EQ(count(r.plan, "look"), 3) << text;  // the first item once, the second on both of its branches
  int ship_second = 0, keep_second = 0;
  for (const auto& n : r.plan.nodes) {
    ship_second += n.action == "ship" && n.args == std::vector<std::string>{second};
    keep_second += n.action == "keep" && n.args == std::vector<std::string>{second};
  }
  EXPECT_EQ(ship_second, 1) << text;
  EXPECT_EQ(keep_second, 1) << text;
  // The goal's conjunct for a: what ship(b) touches never meets it.
  const int a = t.domain().findConstant("a"), b = t.domain().findConstant("b");
  Footprint fp = t.emptyFootprint();
  t.touch(t.actions()[t.findGroundAction("ship", {b})], fp);
  t.touchGoal(fp);
  const Footprint closed = t.close(fp);
  EXPECT_EQ(closed.goal_checks.size(), 1u);
  auto in = [&](const char* pred, int c) {
    int atom = t.findAtom(pred, {c});
    return atom >= 0 && ((closed.atoms[static_cast<std::size_t>(atom) >> 6] >> (atom & 63)) & 1u) != 0;
  };
  EXPECT_TRUE(in("kept", b));  // b's conjunct joined: it meets shipped(b)
  EXPECT_FALSE(in("kept", a));
  EXPECT_FALSE(in("shipped", a));
  // A state where a's conjunct does not hold does not agree with one where it does.
  KState looked, done_a;
  ASSERT_TRUE(t.apply(t.actions()[t.findGroundAction("look", {a})], t.initial(), looked));
  std::vector<std::pair<std::string, KState>> outcomes;
  t.branchOutcomes(looked, BranchPoint{false, t.findAtom("big", {a})}, outcomes);
  ASSERT_EQ(outcomes.size(), 2u);
  ASSERT_TRUE(t.apply(t.actions()[t.findGroundAction("ship", {a})], outcomes[0].second, done_a));
  EXPECT_TRUE(t.agreeOn(done_a, done_a, closed));
  EXPECT_FALSE(t.agreeOn(done_a, outcomes[0].second, closed));  // a sensed big, not yet shipped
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

// After del(LCW, ...) only explicit knowledge remains: a state that knows
// K(!x(a)) explicitly and one that knows it through LCW(x(?o)) agree for a
// subplan that only reads x(a), not for one that deletes the pattern first.
constexpr const char* kForgetLcw = R"(
domain forgetlcw
type obj
constant a: obj
predicate x(obj)
predicate p()
predicate q()
predicate done()

action senseP()
preconds: !Kw(p())
effects: add(Kw, p())

action senseQ()
preconds: !Kw(q())
effects: add(Kw, q())

action mark()
preconds: K(p())
effects: add(Kf, !x(a))

action forget()
effects: del(LCW, x(?o))

action finish()
preconds: K(!x(a))
effects: add(Kf, done())

problem p1 for forgetlcw
init: LCW(x(?o)), K(!done())
goal: K(done())
)";

TEST(SharedSubplans, TheValidatorTellsExplicitFromLcwFalseWhereTheSubplanDeletesThePattern) {
  auto f = Fixture::fromText(kForgetLcw);
  // senseP; p=true: mark, senseQ, q=? -> S; p=false: senseQ, q=? -> S, with
  // S = forget; finish. From p=false x(a) is false only through LCW, and
  // forget makes it unknown.
  Plan plan;
  int done = plan.addDone();
  int fin = plan.addAction("finish", {}, done);
  int shared = plan.addAction("forget", {}, fin);
  int on_q1 = plan.addBranch("q", false, {{"true", shared}, {"false", shared}});
  int on_q2 = plan.addBranch("q", false, {{"true", shared}, {"false", shared}});
  int sense_q1 = plan.addAction("senseQ", {}, on_q1);
  int sense_q2 = plan.addAction("senseQ", {}, on_q2);
  int mark = plan.addAction("mark", {}, sense_q1);
  int on_p = plan.addBranch("p", false, {{"true", mark}, {"false", sense_q2}});
  plan.root = plan.addAction("senseP", {}, on_p);
  PlanCheck c = validatePlan(*f->ground, plan);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.node, fin) << c.str();
  EXPECT_NE(c.path.find("p=false"), std::string::npos) << c.str();
  // Without forget, S reads x(a) as queries see it: shared, and valid.
  Plan kept = plan;
  kept.nodes[static_cast<std::size_t>(on_q1)].on = {{"true", fin}, {"false", fin}};
  kept.nodes[static_cast<std::size_t>(on_q2)].on = {{"true", fin}, {"false", fin}};
  c = validatePlan(*f->ground, kept);
  EXPECT_TRUE(c.valid) << c.str();
  EXPECT_EQ(c.leaves, 4);
  // The search's plan (finish, no forget) passes the same check.
  EXPECT_EQ(testing::planChecked(*f->ground, SearchKind::kDepthFirst).status, PlanStatus::kSolved);
}

// A subplan that reads p(f()) reads whichever p the value of f() names:
// two states with the same value of f() but different knowledge of p(b)
// do not agree on it.
constexpr const char* kReadThroughValue = R"(
domain readthrough
type obj
constant a, b: obj
predicate p(obj)
predicate done()
function f(): obj

action senseP(?o:obj)
preconds: !Kw(p(?o))
effects: add(Kw, p(?o))

action use()
preconds: K(p(f()))
effects: add(Kf, done())

action move(?o:obj)
effects: add(Kf, f() = ?o)

problem p1 for readthrough
init: K(f() = a), K(!done())
goal: K(done())
)";

TEST(SharedSubplans, TheValidatorReplaysASharedSubplanThatReadsAnAtomThroughAFunctionValue) {
  auto f = Fixture::fromText(kReadThroughValue);
  // senseP(b); both outcomes: move(b); use. Wrong for p(b) = false.
  Plan plan;
  int done = plan.addDone();
  int use = plan.addAction("use", {}, done);
  int move = plan.addAction("move", {"b"}, use);
  int on_p = plan.addBranch("p(b)", false, {{"true", move}, {"false", move}});
  plan.root = plan.addAction("senseP", {"b"}, on_p);
  PlanCheck c = validatePlan(*f->ground, plan);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.node, use) << c.str();
  EXPECT_NE(c.path.find("p(b)=false"), std::string::npos) << c.str();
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

// Random subplans from random reachable states of a domain that uses every
// kind of knowledge (Kx, LCW added and deleted, conditional effects, atoms
// and externs read through function values, Kv): whenever two states agree
// on a subplan's footprint, the subplan answers every query alike from both
// and the states stay in agreement step by step.
constexpr const char* kFuzz = R"(
domain fuzz
type obj
type col
constant a, b, c: obj
constant r, g: col
predicate p(obj)
predicate q(obj)
predicate s(obj)
predicate t(obj)
predicate z()
predicate w()
function f(): obj
function h(obj): obj
function k(): col
extern near(obj, obj)

action senseP(?x:obj)
preconds: !Kw(p(?x))
effects: add(Kw, p(?x))

action senseQ(?x:obj)
effects: add(Kw, q(?x))

action senseT(?x:obj)
effects: add(Kw, t(?x))

action senseF()
effects: add(Kv, f())

action senseH(?x:obj)
effects: add(Kv, h(?x))

action senseK()
effects: add(Kv, k())

action setQ(?x:obj)
preconds: K(p(?x))
effects: add(Kf, q(?x))

action clrQ(?x:obj)
effects: del(Kf, q(?x))

action negQ(?x:obj)
preconds: K(!t(?x))
effects: add(Kf, !q(?x))

action unNegQ(?x:obj)
effects: del(Kf, !q(?x))

action unNegT(?x:obj)
effects: del(Kf, !t(?x))

action lcwQOff()
effects: del(LCW, q(?any))

action lcwQOn()
effects: add(LCW, q(?any))

action lcwTOff(?x:obj)
effects: del(LCW, t(?x))

action lcwTOn(?x:obj)
effects: add(LCW, t(?x))

action dynSet()
preconds: Kv(f())
effects: add(Kf, q(f()))

action dynClr()
effects: del(Kf, !t(f()))

action dynRead()
preconds: K(p(f()))
effects: add(Kf, z())

action dynNeg()
preconds: K(!q(f()))
effects: add(Kf, w())

action dynW()
preconds: Kw(t(h(a)))
effects: add(Kf, !p(h(b)))

action assignF(?x:obj)
preconds: K(!q(?x))
effects: add(Kf, f() = ?x)

action copyH(?x:obj)
effects: add(Kf, h(?x) = f())

action fromH(?x:obj)
effects: add(Kf, f() = h(?x))

action unF(?x:obj)
effects: del(Kf, f() = ?x)

action unFH(?x:obj)
effects: del(Kf, f() = h(?x))

action xorQT(?x:obj)
preconds: K(z())
effects: add(Kx, q(?x) | t(?x))

action xorPS(?x:obj)
effects: add(Kx, p(?x) | !s(?x))

action cond(?x:obj)
effects: K(p(?x)) => add(Kf, s(?x)) & del(LCW, t(?any)), K(!p(?x)) => add(Kf, !z()), Kw(q(?x)) => add(Kw, t(?x))

action cond2(?x:obj)
effects: K(f() = ?x) => add(Kf, !q(?x)), K(!t(?x)) => add(Kv, h(?x))

action ext(?x:obj)
preconds: extern(near(f(), ?x))
effects: add(Kf, !s(?x))

action ext2()
preconds: !extern(near(h(a), f()))
effects: add(Kf, z())

action eqH(?x:obj)
preconds: K(h(?x) = f())
effects: add(Kf, w())

action neqH(?x:obj)
preconds: K(h(?x) != f())
effects: del(Kf, w())

action colR()
preconds: K(k() = r)
effects: add(Kf, !w())

action kToF()
preconds: K(k() != g)
effects: del(Kv, f())

action negated(?x:obj)
preconds: !K(q(?x)) & !Kw(t(?x))
effects: add(Kf, t(?x))

action setP(?x:obj)
effects: add(Kf, p(?x))

action unP(?x:obj)
effects: del(Kf, p(?x)), del(Kf, !p(?x))

problem pf for fuzz
init: Kx(p(a) | p(b) | p(c)), LCW(t(?x)), Kw(q(b)), Kv(k()), K(h(a) = b), Kx(s(a) | s(b)), K(!z()), Kx(q(c) | !t(b))
extern-table: near(a, b), near(b, c), near(c, c)
goal: K(w()) & K(z()) | K(!t(a)) & K(q(a))
)";

struct FuzzNode {
  int kind = 0;  // 0 done, 1 action, 2 branch
  int action = -1;
  BranchPoint b;
  std::vector<std::pair<std::string, int>> on;
};

std::string profile(const GroundTask& t, const KState& s, const Footprint& f) {
  std::string out;
  auto in = [](const std::vector<std::uint64_t>& set, int i) {
    return (set[static_cast<std::size_t>(i) >> 6] >> (i & 63)) & 1u;
  };
  for (int a = 0; a < t.numAtoms(); ++a) {
    if (!in(f.atoms, a)) continue;
    out +=
        std::to_string(t.knownTrue(s, a)) + std::to_string(t.knownFalse(s, a)) + std::to_string(t.knownWhether(s, a));
  }
  out += "|";
  for (int fn = 0; fn < t.numFunctions(); ++fn) {
    if (!in(f.fns, fn)) continue;
    out += std::to_string(t.value(s, fn)) + (t.valueKnownWhether(s, fn) ? "v" : "-") + ",";
  }
  return out;
}

void replayFuzz(const GroundTask& t, const std::vector<FuzzNode>& tree, int i, const KState& s, const Footprint& f,
                std::vector<std::string>& trace, std::vector<KState>& states) {
  states.push_back(s);
  trace.push_back(profile(t, s, f));
  const FuzzNode& n = tree[i];
  if (n.kind == 0) {
    trace.push_back(t.isGoal(s) ? "G" : "g");
    return;
  }
  if (n.kind == 1) {
    const GroundAction& a = t.actions()[n.action];
    if (!t.holds(a.pre, s)) {
      trace.push_back("pre");
      return;
    }
    KState next;
    if (!t.apply(a, s, next)) {
      trace.push_back("inc");
      return;
    }
    trace.push_back("ok");
    replayFuzz(t, tree, n.on[0].second, next, f, trace, states);
    return;
  }
  bool known = n.b.on_value ? t.value(s, n.b.id) >= 0 : (t.knownTrue(s, n.b.id) || t.knownFalse(s, n.b.id));
  bool sensed = n.b.on_value ? t.valueKnownWhether(s, n.b.id) : t.knownWhether(s, n.b.id);
  if (!sensed && !known) {
    trace.push_back("nb");
    return;
  }
  std::vector<std::pair<std::string, KState>> outcomes;
  if (known) {
    outcomes.emplace_back(
        n.b.on_value ? t.constantName(t.value(s, n.b.id)) : (t.knownTrue(s, n.b.id) ? "true" : "false"), s);
  } else {
    t.branchOutcomes(s, n.b, outcomes);
  }
  for (auto& [label, child] : outcomes) {
    trace.push_back("o:" + label);
    int target = -1;
    for (const auto& [l, c] : n.on)
      if (l == label) target = c;
    if (target < 0) {
      trace.push_back("nolabel");
      return;
    }
    replayFuzz(t, tree, target, child, f, trace, states);
  }
}

// Options from a state: (applicable actions' successors, branch outcomes).
void successors(const GroundTask& t, const KState& s, std::vector<KState>& out) {
  out.clear();
  KState next;
  for (const GroundAction& a : t.actions()) {
    if (t.holds(a.pre, s) && t.apply(a, s, next)) out.push_back(next);
  }
  std::vector<BranchPoint> points;
  t.branchPoints(s, points);
  std::vector<std::pair<std::string, KState>> outcomes;
  for (const BranchPoint& b : points) {
    t.branchOutcomes(s, b, outcomes);
    for (auto& [l, c] : outcomes) out.push_back(c);
  }
}

int buildTree(const GroundTask& t, std::mt19937& rng, const KState& s, int depth, std::vector<FuzzNode>& tree) {
  std::uniform_int_distribution<int> pct(0, 99);
  FuzzNode n;
  if (depth == 0 || pct(rng) < 12) {
    tree.push_back(n);
    return static_cast<int>(tree.size()) - 1;
  }
  std::vector<BranchPoint> points;
  t.branchPoints(s, points);
  if (!points.empty() && pct(rng) < 35) {
    n.kind = 2;
    n.b = points[std::uniform_int_distribution<std::size_t>(0, points.size() - 1)(rng)];
    std::vector<std::pair<std::string, KState>> outcomes;
    t.branchOutcomes(s, n.b, outcomes);
    for (auto& [l, c] : outcomes) {
      int kid = buildTree(t, rng, c, depth - 1, tree);
      n.on.emplace_back(l, kid);
    }
    tree.push_back(n);
    return static_cast<int>(tree.size()) - 1;
  }
  std::vector<int> app;
  for (int i = 0; i < static_cast<int>(t.actions().size()); ++i) {
    KState next;
    if (t.holds(t.actions()[i].pre, s) && t.apply(t.actions()[i], s, next) && !(next == s)) app.push_back(i);
  }
  n.kind = 1;
  KState next = s;
  if (!app.empty() && pct(rng) < 90) {
    n.action = app[std::uniform_int_distribution<std::size_t>(0, app.size() - 1)(rng)];
    t.apply(t.actions()[n.action], s, next);
  } else {
    n.action = std::uniform_int_distribution<int>(0, static_cast<int>(t.actions().size()) - 1)(rng);
  }
  int kid = buildTree(t, rng, next, depth - 1, tree);
  n.on.emplace_back("", kid);
  tree.push_back(n);
  return static_cast<int>(tree.size()) - 1;
}

Footprint treeFootprint(const GroundTask& t, const std::vector<FuzzNode>& tree) {
  Footprint f = t.emptyFootprint();
  for (const FuzzNode& n : tree) {
    if (n.kind == 0) t.touchGoal(f);
    if (n.kind == 1) t.touch(t.actions()[n.action], f);
    if (n.kind == 2) t.touch(n.b, f);
  }
  return t.close(f);
}

void fuzzTask(const GroundTask& t, unsigned seed, int pool_walks, int trees) {
  std::mt19937 rng(seed);
  std::vector<KState> pool{t.initial()};
  std::unordered_set<KState, KStateHash> seen{t.initial()};
  std::vector<KState> succ;
  for (int w = 0; w < pool_walks; ++w) {
    KState s = pool[std::uniform_int_distribution<std::size_t>(0, pool.size() - 1)(rng)];
    for (int step = 0; step < 6; ++step) {
      successors(t, s, succ);
      if (succ.empty()) break;
      s = succ[std::uniform_int_distribution<std::size_t>(0, succ.size() - 1)(rng)];
      if (seen.insert(s).second) pool.push_back(s);
    }
  }
  long agree = 0, checked = 0, deep = 0;
  for (int k = 0; k < trees; ++k) {
    const KState& A = pool[std::uniform_int_distribution<std::size_t>(0, pool.size() - 1)(rng)];
    std::vector<FuzzNode> tree;
    int root = buildTree(t, rng, A, 1 + k % 5, tree);
    Footprint f = treeFootprint(t, tree);
    std::vector<std::string> ta;
    std::vector<KState> sa;
    replayFuzz(t, tree, root, A, f, ta, sa);
    for (const KState& B : pool) {
      ++checked;
      if (!t.agreeOn(A, B, f)) continue;
      ++agree;
      if (A == B) continue;
      std::vector<std::string> tb;
      std::vector<KState> sb;
      replayFuzz(t, tree, root, B, f, tb, sb);
      if (ta.size() > 3) ++deep;
      bool same = ta == tb && sa.size() == sb.size();
      for (std::size_t i = 0; same && i < sa.size(); ++i) same = t.agreeOn(sa[i], sb[i], f);
      if (!same) {
        std::string ts;
        for (const FuzzNode& n : tree) {
          ts += n.kind == 0   ? std::string("done")
                : n.kind == 1 ? t.actionName(t.actions()[n.action])
                              : "branch " + t.branchLabel(n.b);
          ts += " -> ";
          for (auto& [l, c] : n.on) ts += l + ":" + std::to_string(c) + " ";
          ts += "\n";
        }
        std::string tra, trb;
        for (auto& x : ta) tra += x + " ";
        for (auto& x : tb) trb += x + " ";
        ADD_FAILURE() << "diverged, root " << root << "\n"
                      << ts << "A:\n"
                      << t.describe(A) << "B:\n"
                      << t.describe(B) << "trace A: " << tra << "\ntrace B: " << trb;
        return;
      }
    }
  }
  EXPECT_GT(deep, 1000) << checked << " pairs, " << agree << " agree";
}

TEST(Footprint, StatesThatAgreeOnItReplayRandomSubplansAlike) {
  auto f = Fixture::fromText(kFuzz);
  fuzzTask(*f->ground, 1, 2000, 2000);
}

}  // namespace
}  // namespace kvp::knowledge
