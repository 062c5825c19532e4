// A Scene as a knowledge-level problem of the bartender domain: constants,
// initial knowledge, what is left for sensing, and the errors of the mapping.

#include "kvp/scene_problem.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "knowledge/search/search.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "test_util.h"

namespace kvp {
namespace {

using knowledge::Domain;
using knowledge::GroundTask;
using nlohmann::json;
using test::expectValidation;

Domain bartenderDomain() {
  std::string path = test::sourcePath("models/domains/bartender-symbolic/domain.kvp");
  Domain d;
  auto embedded = knowledge::parseInto(d, test::readFile(path), path);
  EXPECT_FALSE(embedded.has_value());
  return d;
}

json bartenderJson() { return json::parse(test::readFile(test::bartenderScene())); }
Scene load(const json& j) { return Scene::fromJson(j.dump(), "scene.json", test::bartenderDir()); }

int constant(const GroundTask& t, const std::string& name) {
  int c = t.domain().findConstant(name);
  EXPECT_GE(c, 0) << name;
  return c;
}

// True if the initial knowledge adds p(args) (positive) to `db`; -1 in args
// matches a variable (an LCW pattern's wildcard).
bool initHas(const knowledge::Task& t, knowledge::Database db, const std::string& predicate,
             const std::vector<int>& args) {
  for (const auto& e : t.problem.init) {
    if (e.kind != knowledge::Effect::Kind::kAtom || e.db != db || e.negative || !e.add) continue;
    if (t.domain.predicates[static_cast<std::size_t>(e.atom.predicate)].name != predicate) continue;
    if (e.atom.args.size() != args.size()) continue;
    bool same = true;
    for (std::size_t i = 0; i < args.size(); ++i) {
      const auto& a = e.atom.args[i];
      same = same && (args[i] < 0 ? a.kind == knowledge::Term::Kind::kVariable
                                  : a.kind == knowledge::Term::Kind::kConstant && a.id == args[i]);
    }
    if (same) return true;
  }
  return false;
}

TEST(SceneProblem, InitialKnowledgeFollowsTheScene) {
  Scene s = Scene::fromFile(test::bartenderScene());
  Domain d = bartenderDomain();
  knowledge::Task task = sceneTask(s, d);
  knowledge::ConstantExterns externs(true);
  GroundTask g(task.domain, task.problem, &externs);
  const auto& init = g.initial();
  int robot = task.domain.findType("robot"), location = task.domain.findType("location");
  // Every manipulator is a robot with an empty hand.
  std::size_t manipulators = 0;
  for (const auto& r : s.robots()) {
    for (const auto& m : r.manipulators) {
      ++manipulators;
      int c = constant(g, m.name);
      EXPECT_TRUE(task.domain.isSubtype(task.domain.constants[static_cast<std::size_t>(c)].type, robot));
      int a = g.findAtom("handEmpty", {c});
      ASSERT_GE(a, 0);
      EXPECT_TRUE(g.knownTrue(init, a)) << m.name;
    }
  }
  EXPECT_EQ(task.domain.constantsOf(robot).size(), manipulators);
  // Locations: the domain's `dishwasher` is the scene's rack, not a second constant.
  EXPECT_EQ(task.domain.constantsOf(location).size(), s.locations().size());
  for (std::size_t l = 0; l < s.locations().size(); ++l) {
    const auto& loc = s.locations()[l];
    int c = constant(g, loc.name);
    bool occupied = false;
    for (const auto& o : s.objects()) occupied = occupied || o.location == static_cast<int>(l);
    int free = g.findAtom("free", {c});
    ASSERT_GE(free, 0);
    EXPECT_EQ(g.knownTrue(init, free), !occupied && !loc.rack) << loc.name;
    // rack is static (grounding folds it away): look at the initial knowledge itself.
    EXPECT_EQ(initHas(task, knowledge::Database::kKf, "rack", {c}), loc.rack) << loc.name;
  }
  EXPECT_TRUE(initHas(task, knowledge::Database::kLcw, "rack", {-1}));  // LCW(rack(?l))
  // Objects: where they stand is known; what the scene does not say is not.
  for (const auto& o : s.objects()) {
    int c = constant(g, o.name);
    int fn = g.findFunction("getObjectLocation", {c});
    ASSERT_GE(fn, 0);
    EXPECT_EQ(g.value(init, fn), constant(g, s.locations()[static_cast<std::size_t>(o.location)].name)) << o.name;
    int empty = g.findAtom("isEmptyBottle", {c});
    ASSERT_GE(empty, 0);
    auto it = o.attributes.find("isEmptyBottle");
    if (it == o.attributes.end()) {
      EXPECT_FALSE(g.knownWhether(init, empty)) << o.name;
    } else {
      EXPECT_EQ(g.knownTrue(init, empty), it->second) << o.name;
      EXPECT_EQ(g.knownFalse(init, empty), !it->second) << o.name;
    }
  }
  EXPECT_FALSE(task.problem.has_extern_table);
  EXPECT_FALSE(task.problem.goal.has_value());  // the domain's goal applies
}

TEST(SceneProblem, TextIsAProblemTheParserReads) {
  Scene s = Scene::fromFile(test::bartenderScene());
  Domain d = bartenderDomain();
  std::string text = sceneProblemText(s, d);
  EXPECT_NE(text.find("problem bartender for bartender"), std::string::npos) << text;
  EXPECT_NE(text.find("LCW(rack(?l))"), std::string::npos) << text;
  EXPECT_EQ(text.find("dishwasher:"), std::string::npos) << "the domain constant is not redeclared\n" << text;
  // The same text as a problem file next to the domain file.
  knowledge::Task t =
      knowledge::parseTask(test::readFile(test::sourcePath("models/domains/bartender-symbolic/domain.kvp")),
                           "domain.kvp", std::string_view(text), "scene-problem.kvp");
  EXPECT_EQ(t.problem.init.size(), sceneTask(s, d).problem.init.size());
  SceneProblemOptions o;
  o.problem_name = "other";
  o.goal = "K(getObjectLocation(" + s.objects()[0].name + ") = dishwasher)";
  knowledge::Task g = sceneTask(s, d, o);
  EXPECT_EQ(g.problem.name, "other");
  EXPECT_TRUE(g.problem.goal.has_value());
}

TEST(SceneProblem, NewSnapshotNewProblem) {
  Scene s = Scene::fromFile(test::bartenderScene());
  Scene t = s.withObjectAt(s.objects()[0].name, "handoff");
  Domain d = bartenderDomain();
  std::string a = sceneProblemText(s, d), b = sceneProblemText(t, d);
  EXPECT_NE(a.find("K(free(handoff))"), std::string::npos);
  EXPECT_EQ(b.find("K(free(handoff))"), std::string::npos);
  EXPECT_NE(b.find("K(getObjectLocation(" + s.objects()[0].name + ") = handoff)"), std::string::npos) << b;
  EXPECT_NE(b.find("version 2"), std::string::npos);
}

TEST(SceneProblem, MappingErrorsNameTheSceneEntry) {
  Domain d = bartenderDomain();
  {
    json j = bartenderJson();
    j["objects"][0]["attributes"] = {{"isFull", true}};
    Scene s = load(j);
    expectValidation([&] { sceneProblemText(s, d); }, "objects[0].attributes.isFull", "no predicate 'isFull'");
  }
  {
    json j = bartenderJson();
    j["objects"][0]["attributes"] = {{"free", true}};  // free(location), not of a bottle
    Scene s = load(j);
    expectValidation([&] { sceneProblemText(s, d); }, "objects[0].attributes.free", "does not take one bottle");
  }
  {
    json j = bartenderJson();
    j["object_types"][0]["domain_type"] = "glass";
    Scene s = load(j);
    expectValidation([&] { sceneProblemText(s, d); }, "object_types[0].domain_type", "no type 'glass'");
  }
  {
    // An object away from every location: the bartender domain needs one.
    json j = bartenderJson();
    j["objects"][0].erase("at");
    j["objects"][0]["pose"] = {{"position", {5.0, 5.0, 0.9}}};
    Scene s = load(j);
    EXPECT_EQ(s.objects()[0].location, -1);
    expectValidation([&] { sceneProblemText(s, d); }, "objects[0].pose", "stands at no named location (nearest: ");
  }
  {
    // An object by pose only, on a location's spot, is at that location.
    json j = bartenderJson();
    std::string at = j["objects"][0]["at"];
    j["objects"][0].erase("at");
    for (const auto& l : j["locations"]) {
      if (l["name"] == at) j["objects"][0]["pose"] = l["pose"];
    }
    j["objects"][0]["pose"]["position"][2] =
        j["objects"][0]["pose"]["position"][2].get<double>() + 0.5 * Scene::kAtTolerance;
    Scene s = load(j);
    EXPECT_EQ(s.locations()[static_cast<std::size_t>(s.objects()[0].location)].name, at);
  }
  {
    // A scene name that is a domain constant of another type.
    json j = bartenderJson();
    json locations = json::array();
    for (const auto& l : j["locations"]) {
      if (l["name"] != "dishwasher") locations.push_back(l);
    }
    j["locations"] = locations;
    j["objects"][0]["name"] = "dishwasher";
    Scene s = load(j);
    expectValidation([&] { sceneProblemText(s, d); }, "objects[0].name", "is a constant of type location");
  }
  {
    Scene s = Scene::fromFile(test::bartenderScene());
    SceneProblemOptions o;
    o.robot_type = "arm";
    try {
      sceneProblemText(s, d, o);
      ADD_FAILURE() << "no error";
    } catch (const ValidationError& e) {
      EXPECT_NE(e.message().find("no type 'arm'"), std::string::npos) << e.what();
    }
    o = {};
    o.hand_empty = "";  // left out: no handEmpty facts
    EXPECT_EQ(sceneProblemText(s, d, o).find("handEmpty"), std::string::npos);
  }
}

// stay_unless: objects not known p end where they stand.
TEST(SceneProblem, StayUnlessKeepsObjectsNotKnownToBeEmpty) {
  Domain d = bartenderDomain();
  json j = bartenderJson();
  j["objects"] = json::array({j["objects"][0], j["objects"][1]});
  j["objects"][0]["attributes"] = {{"isEmptyBottle", false}};  // known full
  Scene s = load(j);
  const std::string full = s.objects()[0].name, other = s.objects()[1].name;
  const std::string full_at = s.locations()[static_cast<std::size_t>(s.objects()[0].location)].name;

  SceneProblemOptions o;
  o.stay_unless = "isEmptyBottle";
  std::string text = sceneProblemText(s, d, o);
  // The domain's goal, written out, and one conjunct per bottle.
  EXPECT_NE(text.find("goal: (forallK(?v0:object) (K(getObjectLocation(?v0) = dishwasher) | K(!isEmptyBottle(?v0))))"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("(K(getObjectLocation(" + full + ") = " + full_at + ") | K(isEmptyBottle(" + full + ")))"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("K(isEmptyBottle(" + other + ")))"), std::string::npos) << text;

  auto solve = [&](const SceneProblemOptions& options) {
    knowledge::Task task = sceneTask(s, d, options);
    knowledge::ConstantExterns externs(true);
    GroundTask g(task.domain, task.problem, &externs);
    knowledge::SearchLimits limits;
    limits.max_nodes = 20000;
    knowledge::PlanResult r = knowledge::plan(g, knowledge::SearchKind::kDepthFirst, limits);
    if (r.status == knowledge::PlanStatus::kSolved) {
      knowledge::PlanCheck check = knowledge::validatePlan(g, r.plan);
      EXPECT_TRUE(check.valid) << check.str();
    }
    return r.status;
  };
  // With the domain's goal: solved either way (the full bottle may stay).
  EXPECT_EQ(solve(o), knowledge::PlanStatus::kSolved);
  // Asked to move the full bottle to a free place: possible, unless it has to stay.
  std::string free_place;
  for (std::size_t l = 0; l < s.locations().size(); ++l) {
    bool taken = s.locations()[l].rack;
    for (const auto& obj : s.objects()) taken = taken || obj.location == static_cast<int>(l);
    if (!taken) free_place = s.locations()[l].name;
  }
  ASSERT_FALSE(free_place.empty());
  SceneProblemOptions clear;
  clear.goal = "K(getObjectLocation(" + full + ") = " + free_place + ")";
  EXPECT_EQ(solve(clear), knowledge::PlanStatus::kSolved);
  clear.stay_unless = "isEmptyBottle";  // no plan (the search runs into its node limit proving it)
  EXPECT_NE(solve(clear), knowledge::PlanStatus::kSolved);
  // A bottle in a hand has no place to keep.
  SceneProblemOptions held = o;
  held.holding = {{s.robots()[0].manipulators[0].name, full}};
  EXPECT_EQ(sceneProblemText(s, d, held).find("K(getObjectLocation(" + full + ") = "), std::string::npos);

  SceneProblemOptions bad;
  bad.stay_unless = "isFull";
  expectValidation([&] { sceneProblemText(s, d, bad); }, "", "no unary predicate 'isFull'");
}

}  // namespace
}  // namespace kvp
