#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <random>

#include "knowledge/sexp.h"
#include "knowledge/xml.h"
#include "test_util.h"

namespace kvp::knowledge {
namespace {

using testing::Fixture;
using testing::sharedPath;
using testing::sourcePath;

// The paper's Table I, as printed (plus the declarations it relies on).
const char* kTableOne = R"(
type robot, location, object
predicate handEmpty(robot)
predicate inHand(object, robot)
predicate isEmptyBottle(object)
function getObjectLocation(object): location
constant dishwasher: location
extern cached isReachable(location, robot)

action pickUp(?r:robot, ?o:object, ?l:location)
preconds:
  K(?l = getObjectLocation(?o)) &
  K(handEmpty(?r)) &
  K(extern(isReachable(?l, ?r)))
effects:
  del(Kf, ?l = getObjectLocation(?o)),
  del(Kf, handEmpty(?r)),
  add(Kf, inHand(?o, ?r))

goal: forallK(?o:object)
        (K(getObjectLocation(?o) = dishwasher) |
        K(!isEmptyBottle(?o)))
)";

TEST(Parser, AcceptsTableOneAsPrinted) {
  Domain d;
  EXPECT_FALSE(parseInto(d, kTableOne, "table1.kvp").has_value());
  ASSERT_EQ(d.actions.size(), 1u);
  const ActionDecl& a = d.actions[0];
  EXPECT_EQ(a.name, "pickUp");
  ASSERT_EQ(a.params.size(), 3u);
  EXPECT_EQ(d.types[a.params[0].type].name, "robot");
  EXPECT_EQ(a.precondition.op, Formula::Op::kAnd);
  ASSERT_EQ(a.precondition.kids.size(), 3u);
  EXPECT_EQ(a.precondition.kids[2].op, Formula::Op::kExtern);
  ASSERT_EQ(a.effects.size(), 3u);
  // "?l = getObjectLocation(?o)" assigns the function, whichever side it is on.
  EXPECT_EQ(a.effects[0].kind, Effect::Kind::kAssign);
  EXPECT_FALSE(a.effects[0].add);
  EXPECT_EQ(a.effects[0].lhs.kind, Term::Kind::kFunction);
  ASSERT_TRUE(d.goal.has_value());
  EXPECT_EQ(d.goal->op, Formula::Op::kForall);
}

TEST(Parser, AcceptsUnicodeNegationAndCaretConjunction) {
  Domain d;
  parseInto(
      d,
      "type t\npredicate p(t)\npredicate q(t)\naction a(?x:t) preconds: K(¬p(?x)) ^ K(q(?x)) effects: add(Kf, p(?x))",
      "u.kvp");
  const Formula& pre = d.actions[0].precondition;
  ASSERT_EQ(pre.op, Formula::Op::kAnd);
  EXPECT_TRUE(pre.kids[0].negative);
}

TEST(Parser, ReadsThePksRoomDomainAndSolvesIt) {
  auto f = Fixture::fromFiles(testing::sharedPath("benchmarks/pks/room.xml"));
  EXPECT_EQ(f->task.domain.name, "room");
  EXPECT_EQ(f->task.problem.name, "cut-paper");
  EXPECT_GE(f->task.domain.actions.size(), 4u);
  PlanResult r = testing::planChecked(*f->ground, SearchKind::kDepthFirst);
  EXPECT_EQ(r.status, PlanStatus::kSolved);
  PlanResult b = testing::planChecked(*f->ground, SearchKind::kBreadthFirst);
  EXPECT_EQ(b.status, PlanStatus::kSolved);
}

// Each bad input: the message and the exact place.
struct BadInput {
  const char* text;
  const char* message;
  int line, column;
};

class ParserErrors : public ::testing::TestWithParam<BadInput> {};

TEST_P(ParserErrors, NameFileLineColumnAndWhatWasExpected) {
  const BadInput& b = GetParam();
  Domain d;
  try {
    parseInto(d, b.text, "bad.kvp");
    FAIL() << "no error for: " << b.text;
  } catch (const Error& e) {
    EXPECT_NE(e.message().find(b.message), std::string::npos) << "message: " << e.what();
    EXPECT_EQ(e.where().file, "bad.kvp");
    EXPECT_EQ(e.where().line, b.line) << e.what();
    EXPECT_EQ(e.where().column, b.column) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ParserErrors,
    ::testing::Values(
        BadInput{"type t\npredicate p(t)\naction a(?x:t) preconds: K(q(?x))", "unknown predicate or function 'q'", 3,
                 28},
        BadInput{"type t\npredicate p(t, t)\naction a(?x:t) preconds: K(p(?x))",
                 "predicate 'p' takes 2 argument(s), found 1", 3, 28},
        BadInput{"type t\npredicate p(t)\naction a(?x:t) preconds: K(p(?y))", "unbound variable ?y", 3, 30},
        BadInput{"type t\npredicate p(t)\npredicate p(t)", "duplicate definition of predicate 'p'", 3, 11},
        BadInput{"type t, u\npredicate p(t)\nconstant c: u\naction a() preconds: K(p(c))",
                 "argument 1 of predicate 'p' must be of type t", 4, 26},
        BadInput{"type t\npredicate p(t)\naction a(?x:t) preconds: K(p(?x) effects:", "expected ')', found 'effects'",
                 3, 34},
        BadInput{"type t\nfrobnicate", "expected a declaration", 2, 1},
        BadInput{"type t\naction a(?x:nosuch)", "unknown type 'nosuch'", 2, 13},
        BadInput{"type t\npredicate p(t)\naction a(?x:t) preconds: K(extern(isFar(?x)))", "unknown extern 'isFar'", 3,
                 35},
        BadInput{"type t\npredicate p(t)\naction a(?x:t) preconds: K(p(?x)) $", "unexpected character '$'", 3, 35},
        BadInput{"type t\nfunction f(t): t\naction a(?x:t) preconds: Kv(?x)", "Kv(...) needs a function term", 3, 29}));

TEST(Parser, PksErrorsPointIntoTheXmlFile) {
  const char* xml =
      "<pks>\n<domain name=\"d\">\n<symbols><predicates>p/1</predicates></symbols>\n<actions>\n"
      "<action name=\"a\"><params>?x</params>\n<preconds>K(q(?x))</preconds></action>\n</actions></domain></pks>";
  Domain d;
  try {
    parseInto(d, xml, "bad.xml");
    FAIL();
  } catch (const TypeError& e) {
    EXPECT_NE(e.message().find("unknown predicate or function 'q'"), std::string::npos) << e.what();
    EXPECT_EQ(e.where().line, 6);
    EXPECT_EQ(e.where().column, 13);
  }
}

// An arity beyond int made std::stoi throw std::out_of_range ("internal
// error: stoi", kvp exit 3); it is a ParseError at the number, as is one
// beyond the bound (it sizes a vector).
TEST(Parser, PksArityIsRangeChecked) {
  for (const std::string arity : {"99999999999999999999999", "2147483648", "65"}) {
    SCOPED_TRACE(arity);
    const std::string xml =
        "<pks>\n<domain name=\"d\">\n<symbols><predicates>p/1, q/" + arity + "</predicates></symbols>\n</domain></pks>";
    Domain d;
    try {
      parseInto(d, xml, "big.xml");
      FAIL() << "no error";
    } catch (const ParseError& e) {
      EXPECT_NE(e.message().find("an arity " + arity + " is out of range [0, 64]"), std::string::npos) << e.what();
      EXPECT_EQ(e.where().file, "big.xml");
      EXPECT_EQ(e.where().line, 3);
      EXPECT_EQ(e.where().column, 29);
    } catch (const std::exception& e) {
      FAIL() << "not a ParseError: " << e.what();
    }
  }
  Domain d;
  parseInto(d, "<pks>\n<domain name=\"d\">\n<symbols><predicates>p/64</predicates></symbols>\n</domain></pks>",
            "ok.xml");
}

TEST(Parser, ProblemErrorsNameTheProblemFile) {
  std::string domain = "type t\npredicate p(t)\n";
  try {
    parseTask(domain, "d.kvp", std::string_view("problem x\nobjects: a: t\ninit: K(p(b))\ngoal: K(p(a))"), "p.kvp");
    FAIL();
  } catch (const TypeError& e) {
    EXPECT_EQ(e.where().file, "p.kvp");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_NE(e.message().find("unknown constant 'b'"), std::string::npos);
  }
  EXPECT_THROW(parseTask(domain, "d.kvp"), ParseError);  // no problem anywhere
  EXPECT_THROW(loadTask("/nonexistent/domain.kvp"), NotFoundError);
}

TEST(Parser, DetectsFormat) {
  EXPECT_EQ(detectFormat("<?xml version=\"1.0\"?>\n<!-- c -->\n<pks>"), Format::kPks);
  EXPECT_EQ(detectFormat("type t"), Format::kKvp);
}

// Random garbage and random truncations of real files: an Error, never a crash or hang.
TEST(Parser, GarbageNeverCrashes) {
  std::mt19937 rng(7);
  std::string real = readTextFile(testing::sourcePath("models/domains/bartender-symbolic/domain.kvp"));
  std::string xml = readTextFile(testing::sharedPath("benchmarks/pks/room.xml"));
  const std::string alphabet = "()?:,;&|!=>{}<>/ aK_wvfx\n\"'-#^";
  int errors = 0;
  for (int i = 0; i < 2000; ++i) {
    std::string text;
    if (i % 3 == 0) {
      for (int k = 0; k < 60; ++k) text += alphabet[rng() % alphabet.size()];
    } else {
      const std::string& base = i % 3 == 1 ? real : xml;
      text = base.substr(0, rng() % base.size());
      if (!text.empty()) text[rng() % text.size()] = alphabet[rng() % alphabet.size()];
    }
    Domain d;
    try {
      parseInto(d, text, "fuzz");
    } catch (const Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 1000);
}

// formulaToString writes what the parser reads back to the same formula:
// printed, parsed as a problem's goal and printed again, the text is the same.
std::string reprinted(Domain d, const std::string& text) {
  auto p = parseInto(d, "problem rt for " + d.name + "\ngoal: " + text + "\n", "rt.kvp");
  EXPECT_TRUE(p && p->goal) << text;
  return p && p->goal ? formulaToString(d, *p->goal) : "";
}

TEST(Parser, FormulasPrintAsTheyParse) {
  Domain d;
  parseInto(d, R"(
domain every
type robot, location, object
predicate handEmpty(robot)
predicate isEmptyBottle(object)
function getObjectLocation(object): location
function armAt(robot): location
constant dishwasher, home: location
extern isReachable(location, robot)
extern ready()
goal: (forallK(?o:object) (K(getObjectLocation(?o) = dishwasher) | K(!isEmptyBottle(?o)) | Kw(isEmptyBottle(?o))))
  & existsK(?r:robot) (K(handEmpty(?r)) & K(armAt(?r) != home) & Kv(armAt(?r))
                       & !forallK(?l:location) K(extern(isReachable(?l, ?r))))
  & !K(!extern(ready)) & extern(ready) & true
)",
            "every.kvp");
  ASSERT_TRUE(d.goal.has_value());
  const std::string printed = formulaToString(d, *d.goal);
  for (const char* piece : {"forallK(?v0:object)", "K(!isEmptyBottle(?v0))", "Kw(isEmptyBottle(?v0))",
                            "K(armAt(?v1) != home)", "Kv(armAt(?v1))", "!forallK(?v2:location)",
                            "!forallK(?v2:location) extern(isReachable(?v2, ?v1))", "!!extern(ready)", "true"}) {
    EXPECT_NE(printed.find(piece), std::string::npos) << piece << " in " << printed;
  }
  EXPECT_EQ(reprinted(d, printed), printed);

  // The goals of the domain collection and the PKS benchmark.
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& dir : std::filesystem::directory_iterator(sourcePath("models/domains"))) {
    const std::string domain = (dir.path() / "domain.kvp").string();
    if (!std::filesystem::exists(domain)) continue;
    for (const auto& f : std::filesystem::directory_iterator(dir.path())) {
      if (f.path().extension() == ".kvp" && f.path().filename() != "domain.kvp") {
        files.emplace_back(domain, f.path().string());
      }
    }
  }
  files.emplace_back(sharedPath("benchmarks/pks/room.xml"), "");
  int goals = 0;
  for (const auto& [domain, problem] : files) {
    SCOPED_TRACE(problem.empty() ? domain : problem);
    Task t = problem.empty() ? loadTask(domain) : loadTask(domain, problem);
    const Formula* goal = t.problem.goal ? &*t.problem.goal : t.domain.goal ? &*t.domain.goal : nullptr;
    if (!goal) continue;
    const std::string text = formulaToString(t.domain, *goal);
    EXPECT_EQ(reprinted(t.domain, text), text);
    ++goals;
  }
  EXPECT_GT(goals, 20);
}

// Nesting past the readers' limit is a parse error that says where, never a
// stack overflow; what real domains nest (far less) still reads.
TEST(Parser, DeepNestingIsAnErrorNotACrash) {
  auto expectTooDeep = [](const std::function<void()>& read, const std::string& what) {
    try {
      read();
      ADD_FAILURE() << what << ": read without an error";
    } catch (const ParseError& e) {
      EXPECT_NE(e.message().find("nested more than"), std::string::npos) << what << ": " << e.what();
      EXPECT_GT(e.where().line, 0) << what;
    }
  };
  const std::string head = "domain d\ntype t\npredicate p(t)\nconstant c: t\n";
  auto nested = [](int levels, const std::string& open, const std::string& inner, const std::string& close) {
    std::string s;
    for (int i = 0; i < levels; ++i) s += open;
    s += inner;
    for (int i = 0; i < levels; ++i) s += close;
    return s;
  };
  for (int levels : {100'000, 1'000}) {
    expectTooDeep([&] { parseTask(head + "goal: " + nested(levels, "(", "K(p(c))", ")"), "deep.kvp"); }, "parentheses");
    expectTooDeep([&] { parseTask(head + "goal: " + nested(levels, "!", "K(p(c))", ""), "deep.kvp"); }, "negations");
    expectTooDeep(
        [&] {
          parseTask(head + "action a()\npreconds: true\neffects: " + nested(levels, "true => ", "add(Kf, p(c))", ""),
                    "deep.kvp");
        },
        "effects");
    expectTooDeep([&] { detail::readSexps(nested(levels, "(", "x", ")"), "deep.pddl"); }, "s-expressions");
    expectTooDeep([&] { detail::readXml(nested(levels, "<a>", "", "</a>"), "deep.xml"); }, "XML elements");
  }
  // Below the limit it reads.
  Domain d;
  parseInto(d, head + "goal: " + nested(150, "(", "K(p(c))", ")"), "ok.kvp");
  EXPECT_TRUE(d.goal.has_value());
  EXPECT_EQ(detail::readSexps(nested(150, "(", "x", ")"), "ok.pddl").size(), 1u);
}

}  // namespace
}  // namespace kvp::knowledge
