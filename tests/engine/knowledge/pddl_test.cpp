// The PDDL front end: parsing with error locations, the translation of each
// construct to the knowledge level, and a sample of the classical and
// contingent benchmarks in ../shared/benchmarks planned and validated.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "knowledge/pddl.h"
#include "knowledge/world.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

struct PddlFixture {
  Task task;
  std::unique_ptr<GroundTask> ground;
};

std::unique_ptr<PddlFixture> fromText(const std::string& domain, const std::string& problem) {
  auto f = std::make_unique<PddlFixture>();
  f->task = parseTask(domain, "d.pddl", std::string_view(problem), "p.pddl");
  f->ground = std::make_unique<GroundTask>(f->task.domain, f->task.problem);
  return f;
}

std::unique_ptr<PddlFixture> fromFiles(const std::string& domain, const std::string& problem) {
  auto f = std::make_unique<PddlFixture>();
  f->task = loadTask(domain, problem);
  f->ground = std::make_unique<GroundTask>(f->task.domain, f->task.problem);
  return f;
}

// Parses and returns the error's "line:column: message", or "" if none.
std::string errorOf(const std::string& domain, const std::string& problem = "") {
  try {
    if (problem.empty()) {
      Domain d;
      parseInto(d, domain, "d.pddl");
    } else {
      parseTask(domain, "d.pddl", std::string_view(problem), "p.pddl");
    }
  } catch (const Error& e) {
    return std::to_string(e.where().line) + ":" + std::to_string(e.where().column) + ": " + e.message();
  }
  return "";
}

int atomIndex(const GroundTask& t, const std::string& pred, const std::vector<std::string>& args) {
  std::vector<int> ids;
  for (const auto& a : args) ids.push_back(t.domain().findConstant(a));
  return t.findAtom(pred, ids);
}

// "true", "false" (known), "whether" (Kw), "unknown", or "absent" (not a ground atom of the task).
std::string knowledgeOf(const GroundTask& t, const KState& s, const std::string& pred,
                        const std::vector<std::string>& args) {
  int a = atomIndex(t, pred, args);
  if (a < 0) return "absent";
  if (t.knownTrue(s, a)) return "true";
  if (t.knownFalse(s, a)) return "false";
  return t.knownWhether(s, a) ? "whether" : "unknown";
}

const char* kMini = R"(; a comment before the define
(define (domain Mini)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types truck - vehicle vehicle place)
  (:constants depot - place)
  (:predicates (at ?v - vehicle ?p - place) (Fuel ?v))
  (:action drive
    :parameters (?v - truck ?from ?to - place)
    :precondition (and (at ?v ?from) (not (= ?from ?to)) (fuel ?v))
    :effect (and (at ?v ?to) (not (at ?v ?from)))))
)";

const char* kMiniProblem = R"((define (problem one) (:domain mini)
  (:objects t1 - truck a b - place)
  (:init (at t1 a) (fuel t1))
  (:goal (and (at t1 depot) (not (at t1 a)))))
)";

TEST(Pddl, DetectsPddlAfterComments) {
  EXPECT_EQ(detectFormat("; c\n;; d\n  ( DEFINE (domain x))"), Format::kPddl);
  EXPECT_EQ(detectFormat("(define (domain x))"), Format::kPddl);
  EXPECT_EQ(detectFormat("type t"), Format::kKvp);
  EXPECT_EQ(detectFormat("(defined"), Format::kKvp);
  EXPECT_FALSE(looksLikePddl("<pks>"));
}

TEST(Pddl, DeclarationsTypesAndLowerCase) {
  Domain d;
  EXPECT_FALSE(parseInto(d, kMini, "d.pddl").has_value());
  EXPECT_EQ(d.name, "mini");
  int truck = d.findType("truck"), vehicle = d.findType("vehicle"), place = d.findType("place");
  ASSERT_GT(truck, 0);
  ASSERT_GT(vehicle, 0);
  EXPECT_EQ(d.types[truck].parent, vehicle);  // parent declared after the child
  EXPECT_EQ(d.types[vehicle].parent, 0);      // object is the root "any"
  EXPECT_EQ(d.types[place].parent, 0);
  EXPECT_GE(d.findPredicate("fuel"), 0);  // "Fuel" lower-cased
  EXPECT_EQ(d.predicates[d.findPredicate("fuel")].arg_types, std::vector<int>{0});
  EXPECT_EQ(d.constants[d.findConstant("depot")].type, place);
  ASSERT_EQ(d.actions.size(), 1u);
  const ActionDecl& a = d.actions[0];
  ASSERT_EQ(a.params.size(), 3u);
  EXPECT_EQ(a.params[1].name, "from");
  EXPECT_EQ(a.params[2].type, place);
  // precondition: K(at(?v, ?from)) & K(?from != ?to) & K(fuel(?v))
  ASSERT_EQ(a.precondition.op, Formula::Op::kAnd);
  ASSERT_EQ(a.precondition.kids.size(), 3u);
  EXPECT_EQ(a.precondition.kids[0].op, Formula::Op::kKnowAtom);
  EXPECT_FALSE(a.precondition.kids[0].negative);
  EXPECT_EQ(a.precondition.kids[1].op, Formula::Op::kKnowEqual);
  EXPECT_TRUE(a.precondition.kids[1].negative);
  // effects: the delete first (as add(Kf, !p)), then the add.
  ASSERT_EQ(a.effects.size(), 2u);
  EXPECT_EQ(a.effects[0].db, Database::kKf);
  EXPECT_TRUE(a.effects[0].add);
  EXPECT_TRUE(a.effects[0].negative);
  EXPECT_FALSE(a.effects[1].negative);
}

TEST(Pddl, ClassicalInitIsClosedWithLcwAndSolves) {
  auto f = fromText(kMini, kMiniProblem);
  const Problem& p = f->task.problem;
  int lcw = 0;
  for (const auto& e : p.init) {
    if (e.db == Database::kLcw) {
      ++lcw;
      for (const auto& a : e.atom.args) EXPECT_EQ(a.id, -1);
    }
  }
  EXPECT_EQ(lcw, 2);  // one pattern per predicate
  const GroundTask& t = *f->ground;
  EXPECT_EQ(knowledgeOf(t, t.initial(), "at", {"t1", "b"}), "false");
  EXPECT_EQ(knowledgeOf(t, t.initial(), "at", {"t1", "a"}), "true");
  PlanResult r = testing::planChecked(t, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().branches, 0);
}

TEST(Pddl, DeleteThenAddLeavesTheAtomTrue) {
  const char* d = R"((define (domain t) (:predicates (p) (q))
    (:action a :parameters () :precondition (not (q)) :effect (and (p) (not (p)) (q)))))";
  const char* p = R"((define (problem x) (:domain t) (:init (p)) (:goal (and (p) (q)))))";
  auto f = fromText(d, p);
  PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  EXPECT_EQ(r.status, PlanStatus::kSolved);
}

TEST(Pddl, QuantifiersConditionalEffectsAndImply) {
  const char* d = R"((define (domain t) (:requirements :adl)
    (:types item)
    (:predicates (in ?i - item) (done ?i - item) (flag))
    (:action collect :parameters ()
      :precondition (exists (?i - item) (in ?i))
      :effect (forall (?i - item) (when (in ?i) (done ?i))))
    (:action finish :parameters ()
      :precondition (forall (?i - item) (imply (in ?i) (done ?i)))
      :effect (flag))))";
  const char* p = R"((define (problem x) (:domain t) (:objects a b c - item)
    (:init (in a) (in c)) (:goal (and (flag) (not (done b))))))";
  auto f = fromText(d, p);
  const ActionDecl& collect = f->task.domain.actions[0];
  EXPECT_EQ(collect.precondition.op, Formula::Op::kExists);
  ASSERT_EQ(collect.effects.size(), 1u);
  EXPECT_EQ(collect.effects[0].kind, Effect::Kind::kForall);
  // forall body: "condition not known false => forget !done", "K(in) => add done"
  ASSERT_EQ(collect.effects[0].body.size(), 2u);
  EXPECT_EQ(collect.effects[0].body[0].kind, Effect::Kind::kWhen);
  EXPECT_FALSE(collect.effects[0].body[0].body[0].add);
  EXPECT_TRUE(collect.effects[0].body[1].body[0].add);
  PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved) << r.plan.toText();
  EXPECT_EQ(r.plan.toText().find("finish") != std::string::npos, true);
}

const char* kSensing = R"((define (domain s)
  (:types box)
  (:predicates (full ?b - box) (taken ?b - box) (mark ?b - box) (seen))
  (:action look :parameters (?b - box) :observe (full ?b))
  (:action take :parameters (?b - box) :precondition (full ?b) :effect (taken ?b))
  (:action stamp :parameters (?b - box) :effect (when (full ?b) (mark ?b)))))";

TEST(Pddl, ContingentInitOneofUnknownOrAndObserve) {
  const char* p = R"((define (problem x) (:domain s) (:objects b1 b2 b3 b4 - box)
    (:init (unknown (full b4)) (oneof (full b1) (full b2)) (or (full b3) (not (seen))) (taken b3))
    (:goal (exists (?b - box) (taken ?b)))))";
  auto f = fromText(kSensing, p);
  const Problem& pr = f->task.problem;
  int kx = 0, at_least_one = 0;
  for (const auto& e : pr.init) {
    if (e.kind == Effect::Kind::kXor) ++(e.exclusive ? kx : at_least_one);
    // full (uncertain) and mark (target of a conditional effect) get no LCW.
    if (e.db == Database::kLcw) {
      EXPECT_NE(f->task.domain.predicates[e.atom.predicate].name, "full");
      EXPECT_NE(f->task.domain.predicates[e.atom.predicate].name, "mark");
      EXPECT_NE(f->task.domain.predicates[e.atom.predicate].name, "seen");
    }
  }
  EXPECT_EQ(kx, 1);
  EXPECT_EQ(at_least_one, 1);  // (or (full b3) (not (seen)))
  ASSERT_EQ(pr.notes.size(), 1u);
  EXPECT_NE(pr.notes[0].find("(or ...) clause(s) in :init are kept as at-least-one constraints"), std::string::npos);
  const GroundTask& t = *f->ground;
  const KState& s = t.initial();
  for (const char* b : {"b1", "b2", "b3", "b4"}) EXPECT_EQ(knowledgeOf(t, s, "full", {b}), "unknown") << b;
  EXPECT_EQ(knowledgeOf(t, s, "mark", {"b1"}), "false");   // listed explicitly
  EXPECT_EQ(knowledgeOf(t, s, "taken", {"b1"}), "false");  // by LCW
  EXPECT_EQ(knowledgeOf(t, s, "taken", {"b3"}), "true");
  EXPECT_NE(knowledgeOf(t, s, "seen", {}), "false");
  EXPECT_NE(knowledgeOf(t, s, "seen", {}), "true");
  // look adds Kw(full(?b)).
  const ActionDecl& look = f->task.domain.actions[0];
  ASSERT_EQ(look.effects.size(), 1u);
  EXPECT_EQ(look.effects[0].db, Database::kKw);
}

TEST(Pddl, SensingPlanBranchesOnTheOneof) {
  const char* p = R"((define (problem x) (:domain s) (:objects b1 b2 - box)
    (:init (oneof (full b1) (full b2)))
    (:goal (or (taken b1) (taken b2)))))";
  auto f = fromText(kSensing, p);
  PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().branches, 1);
}

// (or (full b1) (full b2) (full b3)): at least one is full. Looking at b1
// and b2 and finding both empty leaves b3 known full (R2); finding b1 full
// says nothing about the others (no R1), and an outcome with all three
// empty is pruned (R3).
TEST(Pddl, OrClauseInfersTheLastLiteralButNotTheOthers) {
  const char* p = R"((define (problem x) (:domain s) (:objects b1 b2 b3 - box)
    (:init (or (full b1) (full b2) (full b3)))
    (:goal (or (taken b1) (taken b2) (taken b3)))))";
  auto f = fromText(kSensing, p);
  const GroundTask& t = *f->ground;
  auto look = [&](const KState& s, const char* b, bool full) {
    int a = t.findGroundAction("look", {t.domain().findConstant(b)});
    KState after, out;
    EXPECT_TRUE(t.apply(t.actions()[a], s, after));
    std::vector<std::pair<std::string, KState>> outcomes;
    t.branchOutcomes(after, BranchPoint{false, atomIndex(t, "full", {b})}, outcomes);
    for (auto& [label, child] : outcomes) {
      if (label == (full ? "true" : "false")) return child;
    }
    ADD_FAILURE() << "no outcome " << full << " for " << b;
    return after;
  };
  KState full1 = look(t.initial(), "b1", true);
  EXPECT_EQ(knowledgeOf(t, full1, "full", {"b2"}), "unknown");  // not exclusive
  KState empty12 = look(look(t.initial(), "b1", false), "b2", false);
  EXPECT_EQ(knowledgeOf(t, empty12, "full", {"b3"}), "true");
  // Looking at b3 after that has one outcome only.
  int a3 = t.findGroundAction("look", {t.domain().findConstant("b3")});
  KState after;
  ASSERT_TRUE(t.apply(t.actions()[a3], look(look(t.initial(), "b1", false), "b2", false), after));
  std::vector<BranchPoint> points;
  t.branchPoints(after, points);
  EXPECT_TRUE(points.empty());
  PlanResult r = testing::planChecked(t, SearchKind::kBreadthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().branches, 2);  // b1? b2? else b3
}

TEST(Pddl, ConditionalEffectOnAnUnknownConditionForgets) {
  // stamp(b1) with full(b1) unknown: mark(b1) was known false and is now
  // unknown (not known true), so stamping cannot reach the goal (mark b1).
  const char* p = R"((define (problem x) (:domain s) (:objects b1 - box)
    (:init (unknown (full b1)))
    (:goal (mark b1))))";
  auto f = fromText(kSensing, p);
  const GroundTask& t = *f->ground;
  int mark = atomIndex(t, "mark", {"b1"});
  ASSERT_GE(mark, 0);
  EXPECT_TRUE(t.knownFalse(t.initial(), mark));
  const GroundAction* stamp = nullptr;
  for (const auto& a : t.actions()) {
    if (t.actionName(a).rfind("stamp", 0) == 0) stamp = &a;
  }
  ASSERT_NE(stamp, nullptr);
  KState after;
  ASSERT_TRUE(t.apply(*stamp, t.initial(), after));
  EXPECT_FALSE(t.knownFalse(after, mark));
  EXPECT_FALSE(t.knownTrue(after, mark));
  // Sensing first, then stamping, makes the goal reachable in the true branch only.
  PlanResult r = testing::planChecked(t, SearchKind::kDepthFirst);
  EXPECT_NE(r.status, PlanStatus::kSolved);
}

TEST(Pddl, ConditionalEffectOnAnUnknownConditionRecordsTheCorrelation) {
  // stamp(b1) with full(b1) unknown leaves mark(b1) <-> full(b1) (Kx); looking
  // at the mark then tells whether the box is full.
  const char* d = R"((define (domain c) (:types box)
    (:predicates (full ?b - box) (mark ?b - box) (taken ?b - box))
    (:action stamp :parameters () :effect (when (full b1) (mark b1)))
    (:action look :parameters (?b - box) :observe (mark ?b))
    (:action take :parameters (?b - box) :precondition (full ?b) :effect (taken ?b))))";
  const char* p = R"((define (problem x) (:domain c) (:objects b1 b2 - box)
    (:init (oneof (full b1) (full b2)))
    (:goal (or (taken b1) (taken b2)))))";
  auto f = fromText(d, p);
  const GroundTask& t = *f->ground;
  const GroundAction* stamp = nullptr;
  for (const auto& a : t.actions()) {
    if (t.actionName(a).rfind("stamp", 0) == 0) stamp = &a;
  }
  ASSERT_NE(stamp, nullptr);
  KState after;
  ASSERT_TRUE(t.apply(*stamp, t.initial(), after));
  EXPECT_EQ(knowledgeOf(t, after, "mark", {"b1"}), "unknown");
  EXPECT_EQ(after.xors.size(), 2u);  // the oneof and mark(b1) | !full(b1)
  PlanResult r = testing::planChecked(t, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.toText().find("look(b2)"), std::string::npos) << r.plan.toText();
  // An action that also changes the condition's atom records nothing.
  const char* d2 = R"((define (domain c) (:types box)
    (:predicates (full ?b - box) (mark ?b - box))
    (:action stamp :parameters () :effect (and (when (full b1) (mark b1)) (not (full b1))))))";
  const char* p2 = R"((define (problem x) (:domain c) (:objects b1 b2 - box)
    (:init (oneof (full b1) (full b2))) (:goal (mark b1))))";
  auto g = fromText(d2, p2);
  ASSERT_EQ(g->task.domain.actions[0].effects.size(), 3u);  // (not (full b1)), forget, add: no Kx
}

TEST(Pddl, NondetMakesTheAtomUnknownAndActionCostsAreIgnored) {
  const char* d = R"((define (domain n) (:requirements :action-costs)
    (:predicates (stuck) (clog) (done))
    (:functions (total-cost) - number (dist) - number)
    (:action dunk :parameters () :precondition (not (stuck))
      :effect (and (done) (nondet (stuck)) (increase (total-cost) (dist))))))";
  const char* p = R"((define (problem x) (:domain n) (:init (= (total-cost) 0) (= (dist) 3))
    (:goal (done)) (:metric minimize (total-cost))))";
  auto f = fromText(d, p);
  const GroundTask& t = *f->ground;
  EXPECT_EQ(knowledgeOf(t, t.initial(), "stuck", {}), "false");  // listed, not by LCW
  const GroundAction& dunk = t.actions().at(0);
  KState after;
  ASSERT_TRUE(t.apply(dunk, t.initial(), after));
  EXPECT_EQ(knowledgeOf(t, after, "stuck", {}), "unknown");
  EXPECT_EQ(knowledgeOf(t, after, "done", {}), "true");
  EXPECT_EQ(f->task.problem.notes.size(), 2u);  // numeric functions, :metric
}

TEST(Pddl, WhenConditionThenItsNegationIsUnconditional) {
  // (when (stuck) (not (stuck))) leaves stuck false whatever it was; with a
  // second effect that may make stuck true, it stays conditional.
  const char* d = R"((define (domain u) (:predicates (stuck) (other))
    (:action unstick :parameters () :effect (when (stuck) (not (stuck))))
    (:action mixed :parameters () :effect (and (when (stuck) (not (stuck))) (when (other) (stuck))))))";
  const char* p =
      R"((define (problem x) (:domain u) (:init (unknown (stuck)) (unknown (other))) (:goal (not (stuck)))))";
  auto f = fromText(d, p);
  const GroundTask& t = *f->ground;
  KState after;
  for (const auto& a : t.actions()) {
    ASSERT_TRUE(t.apply(a, t.initial(), after));
    EXPECT_EQ(knowledgeOf(t, after, "stuck", {}), t.actionName(a) == "unstick()" ? "false" : "unknown")
        << t.actionName(a);
  }
}

TEST(Pddl, ConstantsBeforeTheirTypes) {
  const char* d = R"((define (domain o) (:constants a - thing) (:types thing) (:predicates (p ?x - thing))))";
  const char* p = R"((define (problem x) (:domain o) (:init (p a)) (:goal (p a))))";
  auto f = fromText(d, p);
  EXPECT_EQ(f->task.domain.constants[f->task.domain.findConstant("a")].type, f->task.domain.findType("thing"));
}

TEST(Pddl, KReplannerSensor) {
  const char* d = R"((define (domain k) (:predicates (p) (q) (r))
    (:sensor see :parameters () :condition (r) :sensed (p))
    (:action act :parameters () :precondition (p) :effect (q))))";
  const char* p = R"((define (problem x) (:domain k) (:init (r) (unknown (p))) (:goal (or (q) (not (p))))))";
  auto f = fromText(d, p);
  const ActionDecl& see = f->task.domain.actions[0];
  EXPECT_EQ(see.precondition.op, Formula::Op::kKnowAtom);
  ASSERT_EQ(see.effects.size(), 1u);
  EXPECT_EQ(see.effects[0].db, Database::kKw);
  PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.shape().branches, 1);
}

TEST(Pddl, ErrorsCarryLocations) {
  EXPECT_EQ(errorOf("(define (domain d)\n  (:predicates (p))"), "1:1: '(' is not closed");
  EXPECT_EQ(errorOf("(define (domain d))\n)"), "2:1: unexpected ')'");
  EXPECT_EQ(errorOf("(define (domain d) (:types a - (either b c)))"), "1:32: 'either' types are not supported");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p ?x - thing)))"), "1:41: unknown type 'thing'");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p ?x))\n (:action a :parameters (?y)\n"
                    "   :precondition (q ?y)))"),
            "3:19: unknown predicate 'q'");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p ?x))\n (:action a :parameters (?y)\n"
                    "   :precondition (p ?y ?y)))"),
            "3:19: predicate 'p' takes 1 argument(s), found 2");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p ?x))\n (:action a :parameters (?y)\n"
                    "   :effect (p ?z)))"),
            "3:15: unbound variable ?z");
  EXPECT_EQ(errorOf("(define (domain d) (:types a b) (:predicates (p ?x - a))\n (:constants c - b)\n"
                    " (:action x :parameters () :effect (p c)))"),
            "3:39: argument 1 of predicate 'p' must be of type a, found c of type b");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p))\n (:action x :parameters () :effect (increase (f) 1)))"),
            "2:36: numeric effects are not supported ('increase')");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p))\n (:action x :duration 3))"),
            "2:13: unknown action keyword :duration (expected :parameters, :precondition, :effect or :observe)");
  EXPECT_EQ(errorOf("(define (domain d) (:derived (p) (q)))"), "1:20: :derived is not supported");
  EXPECT_EQ(
      errorOf("(define (domain d) (:predicates (p)))", "(define (problem x) (:domain d)\n (:init (q)) (:goal (p)))"),
      "2:10: unknown predicate 'q'");
  EXPECT_EQ(
      errorOf("(define (domain d) (:predicates (p)))", "(define (problem x) (:domain d)\n (:init (p)) (:goal (p ?x)))"),
      "2:24: unbound variable ?x");
  EXPECT_EQ(
      errorOf("(define (domain d) (:predicates (p)))", "(define (problem x) (:domain d)\n (:init (p)) (:gaol (p)))"),
      "2:14: expected a problem section (:domain, :objects, :init, :goal, :metric), found '(:gaol ...)'");
  EXPECT_EQ(errorOf("(define (domain d) (:predicates (p)))", "(define (problem x) (:domain d) (:init (p)))"),
            "1:1: problem x has no goal (and its domain none)");
}

// --- benchmarks ------------------------------------------------------------

struct Instance {
  const char* dir;
  const char* domain;
  const char* problem;
};

std::string benchPath(const std::string& rel) { return testing::sharedPath("benchmarks/" + rel); }

// The domain and the problem file of a benchmark folder holding one of each.
std::pair<std::string, std::string> domainAndProblem(const std::string& dir) {
  std::string domain, problem;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".pddl") continue;
    std::string text = readTextFile(entry.path().string());
    for (char& ch : text) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    (text.find("(problem") != std::string::npos ? problem : domain) = entry.path().string();
  }
  return {domain, problem};
}

TEST(Pddl, ClassicalBenchmarksSolveAndValidate) {
  const Instance sample[] = {
      {"classical/blocks", "domain.pddl", "probBLOCKS-4-0.pddl"},
      {"classical/gripper", "domain.pddl", "prob01.pddl"},
      {"classical/logistics00", "domain.pddl", "probLOGISTICS-4-0.pddl"},
      {"classical/miconic", "domain.pddl", "s1-0.pddl"},
      {"classical/satellite", "domain.pddl", "p01-pfile1.pddl"},
      {"classical/depot", "domain.pddl", "p01.pddl"},
      {"classical/elevators-sat08-strips", "domain.pddl", "p01.pddl"},
  };
  for (const auto& in : sample) {
    std::string dir = benchPath(in.dir);
    if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " not found";
    SCOPED_TRACE(std::string(in.dir) + "/" + in.problem);
    auto f = fromFiles(dir + "/" + in.domain, dir + "/" + in.problem);
    SearchLimits limits;
    limits.max_nodes = 100'000;
    limits.timeout_ms = 4000;
    PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst, limits);
    EXPECT_EQ(r.status, PlanStatus::kSolved) << toString(r.status) << " " << r.stats.limit;
    EXPECT_EQ(r.plan.shape().branches, 0);
    std::printf("  %-40s %-10s %6lld expanded %8.1f ms, %lld actions\n", in.dir, toString(r.status),
                static_cast<long long>(r.stats.expanded), r.stats.time_ms,
                static_cast<long long>(r.plan.shape().actions));
  }
}

TEST(Pddl, ContingentBenchmarksParseAndSolvedPlansValidate) {
  struct Case {
    const char* dir;
    bool must_solve;
  };
  const Case sample[] = {
      {"contingent/CLG_benchmarks/doors5", true},     {"contingent/CLG_benchmarks/ebtcs-10", true},
      {"contingent/CLG_benchmarks/medpks010", true},  {"contingent/CLG_benchmarks/unix1", true},
      {"contingent/CLG_benchmarks/localize3", false}, {"contingent/CLG_benchmarks/colorballs2-2", true},
      {"contingent/CLG_benchmarks/wumpus05", true},   {"contingent/CLG_benchmarks/elog5", false},
      {"contingent/CLG_benchmarks/clog5", true},      {"contingent/contff-tests/bts-010", true},
      {"contingent/contff-tests/btcs-010", true},     {"contingent/contff-tests/ebtcs-010", true},
      {"contingent/contff-tests/btnd-10", true},      {"contingent/contff-tests/blocks-3", true},
      {"contingent/contff-tests/grid-2", true},       {"contingent/contff-tests/logistics-1", false},
      {"contingent/contff-tests/medical-002", false}, {"contingent/contff-tests/medpks10", true},
      {"contingent/contff-tests/omlette-1", false},   {"contingent/contff-tests/rovers-2", true},
      {"contingent/contff-tests/unix-1", true},
  };
  for (const auto& c : sample) {
    std::string dir = benchPath(c.dir);
    if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " not found";
    SCOPED_TRACE(std::string(c.dir));
    auto [domain, problem] = domainAndProblem(dir);
    ASSERT_FALSE(domain.empty() || problem.empty()) << dir;
    std::unique_ptr<PddlFixture> f;
    try {
      f = fromFiles(domain, problem);
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kUnsupported) << e.what();
      std::printf("  %-40s unsupported: %s\n", c.dir, e.what());
      EXPECT_FALSE(c.must_solve) << e.what();
      EXPECT_GT(e.where().line, 0) << e.what();
      continue;
    }
    SearchLimits limits;
    limits.max_nodes = 20'000;
    limits.timeout_ms = 1500;
    PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst, limits);
    if (c.must_solve) {
      EXPECT_EQ(r.status, PlanStatus::kSolved) << toString(r.status) << " " << r.stats.limit;
    }
    if (r.status == PlanStatus::kSolved) {
      // The exact check: the plan works in every initial world the :init allows.
      WorldCheck w = WorldModel::load(domain, problem).validate(r.plan);
      EXPECT_NE(w.status, WorldCheck::Status::kInvalid) << w.str() << "\n" << r.plan.toText();
      std::printf("  %-40s world check: %s\n", c.dir, w.str().c_str());
    }
    std::printf("  %-40s %-10s %6lld expanded %8.1f ms, %lld actions, %lld branches\n", c.dir, toString(r.status),
                static_cast<long long>(r.stats.expanded), r.stats.time_ms,
                static_cast<long long>(r.plan.shape().actions), static_cast<long long>(r.plan.shape().branches));
  }
}

}  // namespace
}  // namespace kvp::knowledge
