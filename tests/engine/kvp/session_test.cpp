// Planning with geometry: the extern library over the bartender scene. The
// tests derive which arm reaches what from the session's own answers and
// check the plans against that; nothing here names a location or a bottle.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "../knowledge/heuristic_check.h"
#include "knowledge/parser.h"
#include "knowledge/validate.h"
#include "kvp/scene_generate.h"
#include "kvp/scene_problem.h"
#include "kvp/session.h"
#include "kvp/timing_table.h"
#include "test_util.h"

namespace kvp {
namespace {

knowledge::Domain bartenderDomain() {
  std::string file = test::bartenderDir() + "/domain.kvp";
  knowledge::Domain d;
  knowledge::parseInto(d, test::readFile(file), file);
  return d;
}

SessionOptions cached() {
  SessionOptions o;
  o.cache_folder = (std::filesystem::temp_directory_path() / "kvp_kvp_test_volumes").string();
  std::filesystem::create_directories(o.cache_folder);
  return o;
}

std::shared_ptr<const Session> sessionFor(const Scene& scene) {
  return Session::create(std::make_shared<const Scene>(scene), cached());
}

// Who reaches what, from the session.
struct Reach {
  std::map<std::string, std::set<std::string>> who;  // location -> manipulators
  std::set<std::string> shared, left_only;
  std::string rack, left, right;
};

Reach reachOf(const Session& s) {
  Reach r;
  const Scene& scene = s.scene();
  r.left = scene.robots().front().manipulators[0].name;
  r.right = scene.robots().back().manipulators[0].name;
  for (const auto& l : scene.locations()) {
    for (const auto& robot : scene.robots()) {
      for (const auto& m : robot.manipulators) {
        if (s.reachable(l.name, m.name).reachable) r.who[l.name].insert(m.name);
      }
    }
    if (l.rack) r.rack = l.name;
    if (r.who[l.name].size() > 1) r.shared.insert(l.name);
    if (r.who[l.name] == std::set<std::string>{r.left}) r.left_only.insert(l.name);
  }
  return r;
}

TEST(Session, TheSceneIsLaidOutForAHandOff) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  Reach r = reachOf(*s);
  ASSERT_FALSE(r.rack.empty());
  EXPECT_EQ(r.who[r.rack], std::set<std::string>{r.right});
  EXPECT_GE(r.left_only.size(), 2u);
  EXPECT_GE(r.shared.size(), 1u);
  // An unreachable answer says why.
  std::string far = *r.left_only.begin();
  ReachAnswer no = s->reachable(far, r.right);
  EXPECT_FALSE(no.reachable);
  EXPECT_FALSE(no.reason.empty());
  // A reachable one has its path: home first, ending at the retreat pose.
  ReachAnswer yes = s->reachable(far, r.left);
  ASSERT_TRUE(yes.reachable) << yes.reason;
  ASSERT_GE(yes.path.size(), 4u);
  EXPECT_THROW(s->reachable("nowhere", r.left), NotFoundError);
  EXPECT_THROW(s->reachable(far, "nobody"), NotFoundError);
  EXPECT_FALSE(s->sweptVolume(r.left, far).bodies.empty());
  EXPECT_TRUE(s->sweptVolume(r.right, far).bodies.empty());
}

TEST(Session, AnArmParkedAtTheHandOffBlocksTheOther) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  Reach r = reachOf(*s);
  std::string shared = *r.shared.begin();
  // Both arms going to the same place collide; an arm at home is out of the way.
  EXPECT_FALSE(s->handsClear(r.right, shared, r.left, shared));
  EXPECT_TRUE(s->handsClear(r.right, shared, r.left, "home"));
  EXPECT_TRUE(s->handsClear(r.left, shared, r.left, shared));  // an arm never blocks itself
  // The left arm far to the left leaves the right arm free to reach the rack.
  EXPECT_TRUE(s->handsClear(r.right, r.rack, r.left, *r.left_only.begin()));
}

// Joint name -> position of `robot` with its first manipulator at chain
// configuration `q` (the other joints at the robot's home).
std::map<std::string, double> jointsAt(const RobotDecl& robot, const Eigen::VectorXd& q) {
  const kinematics::Manipulator m = makeManipulator(robot, robot.manipulators.front());
  std::map<std::string, double> out;
  for (std::size_t j = 0; j < m.chain.jointNames().size(); ++j)
    out[m.chain.jointNames()[j]] = q[static_cast<Eigen::Index>(j)];
  return out;
}

TEST(Session, AnArmStoppedOnItsWayIsBroughtHomeClearOfTheWorldAndTheOtherArm) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  const Scene& scene = s->scene();
  Reach r = reachOf(*s);
  const RobotDecl& left = scene.robots().front();
  const RobotDecl& right = scene.robots().back();
  const kinematics::Manipulator lm = makeManipulator(left, left.manipulators.front());
  const Eigen::VectorXd home = lm.chain.fromModel(left.home_q);

  // Both at home: nothing to do.
  ArmMoves plan = s->homing({{left.name, jointsAt(left, home)}});
  EXPECT_TRUE(plan.motions.empty());
  EXPECT_EQ(plan.unmoved.size(), 2u);

  // The left arm stopped halfway to the rack-side place it reaches alone.
  const ReachAnswer reach = s->reachable(*r.left_only.begin(), r.left);
  ASSERT_TRUE(reach.reachable) << reach.reason;
  const Eigen::VectorXd stopped = reach.path[reach.path.size() / 2];
  plan = s->homing({{left.name, jointsAt(left, stopped)}});
  ASSERT_EQ(plan.motions.size(), 1u);
  const ActionMotion& m = plan.motions.front();
  EXPECT_EQ(m.manipulator, r.left);
  EXPECT_EQ(m.robot, left.name);
  EXPECT_EQ(m.action, "home");
  EXPECT_EQ(m.to, "home");
  ASSERT_EQ(m.segments.size(), 1u);
  const motion::JointPath& path = m.segments.front().path;
  ASSERT_GE(path.size(), 2u);
  EXPECT_LT((path.front() - stopped).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((path.back() - home).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(m.seconds, 0.0);
  EXPECT_EQ(plan.unmoved, std::vector<std::string>{r.right});

  // Bad input says what and where.
  EXPECT_THROW(s->homing({{"nobody", {}}}), NotFoundError);
  std::map<std::string, double> missing = jointsAt(left, stopped);
  missing.erase(missing.begin());
  EXPECT_THROW(s->homing({{left.name, missing}}), ValidationError);
  std::map<std::string, double> nan = jointsAt(left, stopped);
  nan.begin()->second = std::nan("");
  EXPECT_THROW(s->homing({{left.name, nan}}), ValidationError);
  std::map<std::string, double> beyond = jointsAt(left, stopped);
  beyond.begin()->second = lm.chain.upperLimits()[0] + 1.0;
  if (std::isfinite(lm.chain.upperLimits()[0])) {
    EXPECT_THROW(s->homing({{left.name, beyond}}), ValidationError);
  }

  // Both arms at the grasp pose of the place they share: each stands in
  // the other, and neither may move through it.
  ASSERT_FALSE(r.shared.empty());
  const ReachAnswer lshared = s->reachable(*r.shared.begin(), r.left);
  const ReachAnswer rshared = s->reachable(*r.shared.begin(), r.right);
  ASSERT_TRUE(lshared.reachable && rshared.reachable);
  try {
    s->homing({{left.name, jointsAt(left, lshared.path[lshared.path.size() - 2])},
               {right.name, jointsAt(right, rshared.path[rshared.path.size() - 2])}});
    ADD_FAILURE() << "both arms at one grasp pose";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConflict);
    EXPECT_NE(std::string(e.what()).find("has no free way: it stands in collision (with arm "), std::string::npos)
        << e.what();
  }
}

TEST(Session, AMoveToJointsGoesOnlyWhereItIsFreeAndWithinLimits) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  const Scene& scene = s->scene();
  Reach r = reachOf(*s);
  const RobotDecl& left = scene.robots().front();
  const kinematics::Manipulator lm = makeManipulator(left, left.manipulators.front());
  const Eigen::VectorXd home = lm.chain.fromModel(left.home_q);
  const std::string first = lm.chain.jointNames().front();

  // One joint named: that arm moves, its other joints stay, and it ends at
  // no place.
  ArmMoves moves = s->moveTo({}, left.name, {{first, home[0] + 0.3}});
  ASSERT_EQ(moves.motions.size(), 1u);
  const ActionMotion& m = moves.motions.front();
  EXPECT_EQ(m.action, "move");
  EXPECT_EQ(m.from, "home");
  EXPECT_EQ(m.to, "");
  const Eigen::VectorXd& end = m.segments.front().path.back();
  EXPECT_NEAR(end[0], home[0] + 0.3, 1e-9);
  EXPECT_LT((end.tail(end.size() - 1) - home.tail(home.size() - 1)).cwiseAbs().maxCoeff(), 1e-9);
  // Back to the home values: the motion ends home.
  const ReachAnswer reach = s->reachable(*r.left_only.begin(), r.left);
  ASSERT_TRUE(reach.reachable);
  std::map<std::string, double> to_home;
  for (std::size_t j = 0; j < lm.chain.jointNames().size(); ++j)
    to_home[lm.chain.jointNames()[j]] = home[static_cast<Eigen::Index>(j)];
  moves = s->moveTo({{left.name, jointsAt(left, reach.path.back())}}, left.name, to_home);
  ASSERT_EQ(moves.motions.size(), 1u);
  EXPECT_EQ(moves.motions.front().to, "home");
  // Already there.
  EXPECT_TRUE(s->moveTo({}, left.name, to_home).motions.empty());

  EXPECT_THROW(s->moveTo({}, left.name, {{"no_such_joint", 0.0}}), ValidationError);
  EXPECT_THROW(s->moveTo({}, left.name, {}), ValidationError);
  EXPECT_THROW(s->moveTo({}, "nobody", {{first, 0.0}}), NotFoundError);
  if (std::isfinite(lm.chain.upperLimits()[0])) {
    EXPECT_THROW(s->moveTo({}, left.name, {{first, lm.chain.upperLimits()[0] + 0.1}}), ValidationError);
  }
  // A goal inside the other arm, standing at the grasp pose of a shared place.
  const ReachAnswer lshared = s->reachable(*r.shared.begin(), r.left);
  const ReachAnswer rshared = s->reachable(*r.shared.begin(), r.right);
  ASSERT_TRUE(lshared.reachable && rshared.reachable);
  const RobotDecl& right = scene.robots().back();
  std::map<std::string, double> into = jointsAt(left, lshared.path[lshared.path.size() - 2]);
  try {
    s->moveTo({{right.name, jointsAt(right, rshared.path[rshared.path.size() - 2])}}, left.name, into);
    ADD_FAILURE() << "a goal inside the other arm";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConflict);
    EXPECT_NE(std::string(e.what()).find("the goal is in collision (with arm " + r.right), std::string::npos)
        << e.what();
  }
}

TEST(Session, TheCameraSeesEveryLocation) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  const Scene& scene = s->scene();
  for (const auto& l : scene.locations()) EXPECT_TRUE(s->inView(l.name, scene.sensors()[0].name)) << l.name;
  EXPECT_THROW(s->inView("nowhere", scene.sensors()[0].name), NotFoundError);
  EXPECT_THROW(s->inView(scene.locations()[0].name, "nosensor"), NotFoundError);
  // A scene whose camera looks up sees nothing.
  nlohmann::json j = nlohmann::json::parse(test::readFile(test::bartenderScene()));
  j["sensors"][0]["pose"]["orientation"] = {0, 0, 0, 1};
  auto up = sessionFor(Scene::fromJson(j.dump(), "up.json", test::bartenderDir()));
  EXPECT_FALSE(up->inView(scene.locations()[0].name, scene.sensors()[0].name));
}

TEST(Session, PlansTheHandOffWithGeometry) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  Reach r = reachOf(*s);
  ScenePlanResult result = s->plan(bartenderDomain());  // validates, and re-checks every motion
  ASSERT_EQ(result.result.status, knowledge::PlanStatus::kSolved);
  EXPECT_EQ(s->recheck(result.result.plan, result), "");

  std::vector<std::string> far_bottles;
  for (const auto& o : s->scene().objects()) {
    const std::string& at = s->scene().locations()[static_cast<std::size_t>(o.location)].name;
    if (r.left_only.count(at) && !o.attributes.count("isEmptyBottle")) far_bottles.push_back(o.name);
  }
  ASSERT_FALSE(far_bottles.empty());
  std::vector<test::Path> all;
  test::paths(result.result.plan, result.result.plan.root, {}, all);
  for (const std::string& bottle : far_bottles) {
    SCOPED_TRACE(bottle);
    int empty_paths = 0;
    for (const test::Path& p : all) {
      auto it = p.outcomes.find("isEmptyBottle(" + bottle + ")");
      ASSERT_NE(it, p.outcomes.end()) << "every path senses " << bottle;
      std::vector<const knowledge::PlanNode*> moves;
      for (const auto* a : p.actions) {
        if ((a->action == "pickUp" || a->action == "putDown") && a->args[1] == bottle) moves.push_back(a);
      }
      if (it->second == "false") {
        for (const auto* m : moves) EXPECT_NE(m->args[2], r.rack) << "a full bottle went into the rack";
        continue;
      }
      ++empty_paths;
      // It ends in the rack, put there by the right arm, which picked it up
      // where the left arm had put it: a place both reach.
      ASSERT_GE(moves.size(), 4u);
      const auto* last = moves.back();
      const auto* take = moves[moves.size() - 2];
      const auto* give = moves[moves.size() - 3];
      EXPECT_EQ(last->action, "putDown");
      EXPECT_EQ(last->args[0], r.right);
      EXPECT_EQ(last->args[2], r.rack);
      EXPECT_EQ(take->action, "pickUp");
      EXPECT_EQ(take->args[0], r.right);
      EXPECT_EQ(give->action, "putDown");
      EXPECT_EQ(give->args[0], r.left);
      EXPECT_EQ(give->args[2], take->args[2]);
      EXPECT_TRUE(r.shared.count(take->args[2])) << take->args[2];
    }
    EXPECT_GT(empty_paths, 0);
  }

  // Every physical action has its motion: a move out, the gripper, a move back.
  int physical = 0;
  for (std::size_t i = 0; i < result.result.plan.nodes.size(); ++i) {
    const auto& n = result.result.plan.nodes[i];
    if (n.kind != knowledge::PlanNode::Kind::kAction || n.action == "senseIfEmpty") continue;
    ++physical;
    auto it = result.node_motion.find(static_cast<int>(i));
    ASSERT_NE(it, result.node_motion.end()) << n.action;
    const ActionMotion& m = result.motions[static_cast<std::size_t>(it->second)];
    EXPECT_EQ(m.manipulator, n.args[0]);
    EXPECT_EQ(m.joint_names.size(), 6u);
    if (n.action == "park") {
      EXPECT_EQ(m.to, "home");
      continue;
    }
    EXPECT_EQ(m.to, n.args[2]);
    ASSERT_EQ(m.segments.size(), 3u);
    EXPECT_EQ(m.segments[1].kind, MotionSegment::Kind::kGripper);
    EXPECT_EQ(m.segments[1].close, n.action == "pickUp");
    EXPECT_NE(m.swept_volume, 0u);
  }
  EXPECT_GT(physical, 0);

  // The Table II rows are there.
  std::string table = timing::tableII(*result.timing);
  for (const char* row :
       {"total domain definition", "volume simplification", "total planning", "motion planning and inverse kinematics",
        "swept volume simplification", "collision checking", "calls to path generation", "collision checks"}) {
    EXPECT_NE(table.find(row), std::string::npos) << row;
  }
  const nlohmann::ordered_json j = toJson(result);
  EXPECT_EQ(j["status"], "solved");
  EXPECT_TRUE(j["stats"]["timing"].contains("planning/collision checking"));
  EXPECT_EQ(j["motions"].size(), result.motions.size());

  // The motion time: the worst path's, and the mean over the paths with
  // outcomes equally likely (each branch halves a path's weight).
  ASSERT_TRUE(result.cost.has_value());
  const auto& nodes = result.result.plan.nodes;
  auto seconds = [&](const test::Path& p) {
    double t = 0;
    for (const auto* a : p.actions) {
      auto it = result.node_motion.find(static_cast<int>(a - nodes.data()));
      if (it != result.node_motion.end()) t += result.motions[static_cast<std::size_t>(it->second)].seconds;
    }
    return t;
  };
  double worst = 0, expected = 0, all_true = -1;
  for (const test::Path& p : all) {
    worst = std::max(worst, seconds(p));
    expected += std::ldexp(seconds(p), -static_cast<int>(p.outcomes.size()));
    bool every_true = true;
    for (const auto& [atom, value] : p.outcomes) every_true = every_true && value == "true";
    if (every_true) all_true = seconds(p);
  }
  for (const auto& m : result.motions) EXPECT_GT(m.seconds, 0.1) << m.action << " " << m.to;
  EXPECT_NEAR(result.cost->worst, worst, 1e-9);
  EXPECT_NEAR(result.cost->expected, expected, 1e-9);
  EXPECT_LT(result.cost->expected, result.cost->worst);
  EXPECT_NEAR(j["cost"]["worst_s"].get<double>(), worst, 1e-9);
  // Every bottle empty, for sure: the expected time is that path's.
  ASSERT_GE(all_true, 0);
  ScenePlanRequest sure;
  sure.prior = {{"isEmptyBottle", 1.0}};
  ScenePlanResult certain = s->plan(bartenderDomain(), sure);
  ASSERT_TRUE(certain.cost.has_value());
  EXPECT_NEAR(certain.cost->expected, all_true, 1e-9);
  ScenePlanRequest impossible;
  impossible.prior = {{"isEmptyBottle", 1.5}};
  EXPECT_THROW(s->plan(bartenderDomain(), impossible), ValidationError);
}

TEST(Session, TheReCheckCatchesAMotionThroughTheCounter) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  ScenePlanResult result = s->plan(bartenderDomain());
  ASSERT_EQ(result.result.status, knowledge::PlanStatus::kSolved);
  ASSERT_FALSE(result.node_motion.empty());
  // Fold the first motion's arm down through the counter half way.
  ActionMotion& m = result.motions[static_cast<std::size_t>(result.node_motion.begin()->second)];
  auto& path = m.segments[0].path;
  Eigen::VectorXd down = path.front();
  down[1] = 0.6;  // shoulder lift: the upper arm below the mounting plane
  path.insert(path.begin() + 1, down);
  EXPECT_NE(s->recheck(result.result.plan, result).find("touches"), std::string::npos);
}

// The scene with an obstacle standing on every place both arms reach, and
// only the bottles `keep` (all when empty), with the content given in `known`.
Scene withSharedPlacesBlocked(const Reach& r, const std::map<std::string, bool>& known,
                              const std::vector<std::string>& keep = {}) {
  nlohmann::json j = nlohmann::json::parse(test::readFile(test::bartenderScene()));
  for (const auto& l : j["locations"]) {
    if (!r.shared.count(l["name"].get<std::string>())) continue;
    nlohmann::json box = {{"name", "block_" + l["name"].get<std::string>()},
                          {"pose", l["pose"]},
                          {"shapes", {{{"box", {0.25, 0.25, 0.5}}, {"origin", {{"position", {0, 0, 0.26}}}}}}}};
    j["obstacles"].push_back(box);
  }
  nlohmann::json objects = nlohmann::json::array();
  for (auto o : j["objects"]) {
    std::string name = o["name"].get<std::string>();
    if (!keep.empty() && std::find(keep.begin(), keep.end(), name) == keep.end()) continue;
    auto it = known.find(name);
    if (it != known.end()) o["attributes"] = {{"isEmptyBottle", it->second}};
    objects.push_back(o);
  }
  j["objects"] = objects;
  return Scene::fromJson(j.dump(), "blocked.json", test::bartenderDir());
}

TEST(Session, BlockingTheHandOffLeavesTheFarBottlesUnreachable) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  Reach r = reachOf(*s);
  std::vector<std::string> far;
  for (const auto& o : s->scene().objects()) {
    const std::string& at = s->scene().locations()[static_cast<std::size_t>(o.location)].name;
    if (r.left_only.count(at) && !o.attributes.count("isEmptyBottle")) far.push_back(o.name);
  }
  ASSERT_FALSE(far.empty());
  // The far bottles only: proving that no plan exists searches the whole space.
  auto blocked = sessionFor(withSharedPlacesBlocked(r, {}, far));
  for (const auto& place : r.shared) {
    for (const auto& m : r.who[place]) {
      ReachAnswer a = blocked->reachable(place, m);
      EXPECT_FALSE(a.reachable) << place << " " << m;
      EXPECT_FALSE(a.reason.empty());
    }
  }
  knowledge::Domain domain = bartenderDomain();
  // Best-first search proves there is no plan (it marks states solved or
  // failed for good; depth-first search re-explores around cycles).
  ScenePlanRequest small;
  small.search = knowledge::SearchKind::kBestFirst;
  small.limits.max_nodes = 200'000;
  // Content unknown: an empty far bottle could never reach the rack.
  EXPECT_EQ(blocked->plan(domain, small).result.status, knowledge::PlanStatus::kUnsolvable);
  // Known full, the goal holds for them as they stand: solvable. With the
  // whole scene, the bottles the right arm can clear are still cleared.
  std::map<std::string, bool> full, empty;
  for (const auto& b : far) full[b] = false, empty[b] = true;
  auto known_full = sessionFor(withSharedPlacesBlocked(r, full, far));
  EXPECT_EQ(known_full->plan(domain, small).result.status, knowledge::PlanStatus::kSolved);
  auto whole = sessionFor(withSharedPlacesBlocked(r, full));
  ScenePlanResult ok = whole->plan(domain, small);
  EXPECT_EQ(ok.result.status, knowledge::PlanStatus::kSolved);
  // Known empty: no plan.
  auto known_empty = sessionFor(withSharedPlacesBlocked(r, empty, far));
  EXPECT_EQ(known_empty->plan(domain, small).result.status, knowledge::PlanStatus::kUnsolvable);
}

TEST(Session, UpdateKeepsTheGeometryWhenOnlyObjectsChange) {
  auto scene = std::make_shared<const Scene>(Scene::fromFile(test::bartenderScene()));
  auto s = Session::create(scene, cached());
  Reach r = reachOf(*s);
  auto entries = s->cacheStats().entries;
  EXPECT_GT(entries, 0);
  const SceneObject& o = scene->objects()[0];
  std::string free_place;
  for (const auto& l : scene->locations()) {
    bool taken = false;
    for (const auto& x : scene->objects())
      taken |= scene->locations()[static_cast<std::size_t>(x.location)].name == l.name;
    if (!taken && !l.rack) free_place = l.name;
  }
  ASSERT_FALSE(free_place.empty());
  auto moved = s->update(std::make_shared<const Scene>(scene->withObjectAt(o.name, free_place)));
  EXPECT_EQ(moved->scene().version(), scene->version() + 1);
  EXPECT_EQ(moved->cacheStats().entries, entries);  // the answers stayed
  // A changed obstacle starts over.
  nlohmann::json j = nlohmann::json::parse(test::readFile(test::bartenderScene()));
  j["obstacles"][0]["pose"]["position"][2] = 0.4;
  auto other = s->update(std::make_shared<const Scene>(Scene::fromJson(j.dump(), "x.json", test::bartenderDir())));
  EXPECT_EQ(other->cacheStats().entries, 0);
}

class GeneratedScene : public ::testing::TestWithParam<std::tuple<int, int, int>> {};

TEST_P(GeneratedScene, PlansAndValidates) {
  auto [bottles, arms, unknown] = GetParam();
  BartenderSceneOptions o;
  o.bottles = bottles;
  o.arms = arms;
  o.known_full = bottles - unknown;
  o.models_dir = test::bartenderDir();
  auto dir = test::freshDir("generated_" + std::to_string(bottles) + "x" + std::to_string(arms));
  Scene scene = Scene::fromJson(generateBartenderScene(o, dir.string()), "generated.json", dir.string());
  EXPECT_EQ(static_cast<int>(scene.robots().size()), arms);
  EXPECT_EQ(static_cast<int>(scene.objects().size()), bottles);
  auto s = sessionFor(scene);
  ScenePlanResult r = s->plan(bartenderDomain());  // knowledge-level validation and the motion re-check
  ASSERT_EQ(r.result.status, knowledge::PlanStatus::kSolved);
  EXPECT_EQ(r.result.plan.shape().leaves, 1 << unknown);
  // Every arm reaches its neighbours' hand-offs and only the last the rack.
  Reach reach = reachOf(*s);
  EXPECT_EQ(reach.who[reach.rack], std::set<std::string>{scene.robots().back().manipulators[0].name});
  EXPECT_EQ(static_cast<int>(reach.shared.size()), arms - 1);
}

INSTANTIATE_TEST_SUITE_P(Bartender, GeneratedScene,
                         ::testing::Values(std::make_tuple(4, 2, 4), std::make_tuple(8, 3, 3),
                                           std::make_tuple(12, 4, 2)));

// A session on a generated bar (kvp scene generate), in a fresh folder.
std::shared_ptr<const Session> generatedBar(int bottles, int arms, int known_full, std::uint64_t seed,
                                            const std::string& folder) {
  BartenderSceneOptions o;
  o.bottles = bottles;
  o.arms = arms;
  o.known_full = known_full;
  o.seed = seed;
  o.models_dir = test::bartenderDir();
  auto dir = test::freshDir(folder);
  return sessionFor(Scene::fromJson(generateBartenderScene(o, dir.string()), "generated.json", dir.string()));
}

// The improvement pass re-orders around sensing (knowledge/reorder.h): on
// a 12x4 bar with every bottle unknown, arms pick up the next bottle
// instead of parking, so the longest branch is shorter; the plan is still
// valid at the knowledge level and in the motion re-check (plan() runs
// both), its nodes grow within ImproveOptions::max_growth, and the worst
// branch's motion time is what it was (a motion goes through home anyway).
TEST(Session, ReorderingAroundSensingTakesParksOutOfALongBar) {
  auto s = generatedBar(12, 4, 0, 4, "generated_reorder");
  ScenePlanRequest in_order;
  in_order.reorder = false;
  const ScenePlanResult before = s->plan(bartenderDomain(), in_order);
  const ScenePlanResult after = s->plan(bartenderDomain());  // re-ordered by default
  ASSERT_EQ(before.result.status, knowledge::PlanStatus::kSolved);
  ASSERT_EQ(after.result.status, knowledge::PlanStatus::kSolved);
  ASSERT_TRUE(after.improved.has_value());
  EXPECT_GT(after.improved->reordered, 0);
  EXPECT_EQ(before.improved->reordered, 0);
  const int depth_before = before.result.plan.shape().depth, depth_after = after.result.plan.shape().depth;
  EXPECT_LT(depth_after, depth_before);
  EXPECT_LT(depth_after, 8 * 12);  // under 8 actions a bottle on its longest branch
  EXPECT_LE(static_cast<double>(after.result.plan.nodes.size()),
            1.75 * static_cast<double>(before.result.plan.nodes.size()) + 1);
  EXPECT_EQ(after.result.plan.shape().leaves, before.result.plan.shape().leaves);
  // Parks on the branch where every bottle is empty (the longest).
  auto parksWhenAllEmpty = [](const knowledge::Plan& plan) {
    int parks = 0;
    for (int n = plan.root;
         n >= 0 && plan.nodes[static_cast<std::size_t>(n)].kind != knowledge::PlanNode::Kind::kDone;) {
      const auto& node = plan.nodes[static_cast<std::size_t>(n)];
      if (node.kind == knowledge::PlanNode::Kind::kAction) {
        parks += node.action == "park";
        n = node.next;
        continue;
      }
      auto t = std::find_if(node.on.begin(), node.on.end(), [](const auto& e) { return e.first == "true"; });
      n = t == node.on.end() ? -1 : t->second;
    }
    return parks;
  };
  EXPECT_LT(parksWhenAllEmpty(after.result.plan), parksWhenAllEmpty(before.result.plan));
  ASSERT_TRUE(before.cost && after.cost);
  EXPECT_NEAR(after.cost->worst, before.cost->worst, 0.01 * before.cost->worst);
  // Both scheduled with the arms at once; the first branch and the slowest
  // free on their clocks (the dense re-check, about 3 s a branch here),
  // with arms starting as soon as the one in their way has passed home.
  ASSERT_TRUE(before.schedule && after.schedule);
  // Without the parks, an arm waits with its next bottle for the hand-over;
  // the next arm still takes it there as soon as the first has passed home
  // on its way out, so the robot is hardly slower (0.5 % here; 4.9 % when
  // it waited for the whole move).
  EXPECT_LT(after.schedule->worst_makespan, 1.02 * before.schedule->worst_makespan);
  for (const ScenePlanResult* r : {&before, &after}) {
    const auto& branches = r->schedule->branches;
    ASSERT_FALSE(branches.empty());
    auto slowest = std::max_element(branches.begin(), branches.end(),
                                    [](const auto& a, const auto& b) { return a.makespan < b.makespan; });
    EXPECT_EQ(s->recheckSchedule(*r, branches.front()), "");
    EXPECT_EQ(s->recheckSchedule(*r, *slowest), "");
  }
}

// Best-first on a scene minimises the worst branch's motion time
// (ScenePlanRequest::motion_costs): on a 4x3 bar with 2 unknown bottles
// (seed 1) its worst branch is faster than best-first's by action count.
TEST(Session, BestFirstMinimisesTheWorstBranchsMotionTime) {
  auto s = generatedBar(4, 3, 2, 1, "generated_costs");
  ScenePlanRequest by_count;
  by_count.search = knowledge::SearchKind::kBestFirst;
  by_count.motion_costs = false;
  ScenePlanRequest by_time = by_count;
  by_time.motion_costs = true;
  const ScenePlanResult counted = s->plan(bartenderDomain(), by_count);
  const ScenePlanResult timed = s->plan(bartenderDomain(), by_time);  // validated and re-checked
  ASSERT_EQ(counted.result.status, knowledge::PlanStatus::kSolved);
  ASSERT_EQ(timed.result.status, knowledge::PlanStatus::kSolved);
  ASSERT_TRUE(counted.cost && timed.cost);
  EXPECT_LT(timed.cost->worst, counted.cost->worst - 1.0);
  EXPECT_LE(counted.result.plan.shape().depth, timed.result.plan.shape().depth);
}

// The relaxed-plan heuristic on a generated 8x3 bar, its externs answered
// by the session's geometry (handsClear on two arms' places): the
// cheapest-first propagation gives what the reference gives, on random
// walks through the bar's states.
TEST(Session, TheHeuristicsCheapestFirstPropagationMatchesTheReferenceOnABar) {
  auto s = generatedBar(8, 3, 4, 3, "generated_heuristic");
  const knowledge::Task task = sceneTask(s->scene(), bartenderDomain());
  auto externs = s->externs();
  const knowledge::GroundTask ground(task.domain, task.problem, externs.get());
  knowledge::testing::compareOnWalks(ground, "8x3 bar", 6, 40, true);
}

TEST(GenerateScene, RejectsWhatCannotBeBuilt) {
  BartenderSceneOptions o;
  o.models_dir = test::bartenderDir();
  o.arms = 1;
  EXPECT_THROW(generateBartenderScene(o, "."), ValidationError);
  o.arms = 2;
  o.bottles = 13;  // 5·2 + 3 places
  EXPECT_NO_THROW(generateBartenderScene(o, "."));
  o.bottles = 14;
  EXPECT_THROW(generateBartenderScene(o, "."), ValidationError);
  o.bottles = 4;
  o.known_full = 5;
  EXPECT_THROW(generateBartenderScene(o, "."), ValidationError);
  o.known_full = 0;
  o.models_dir = "/nonexistent";
  EXPECT_THROW(generateBartenderScene(o, "."), ValidationError);
  // Same seed, same scene; another seed, other places.
  o.models_dir = test::bartenderDir();
  o.bottles = 5;
  EXPECT_EQ(generateBartenderScene(o, "."), generateBartenderScene(o, "."));
  BartenderSceneOptions p = o;
  p.seed = 2;
  EXPECT_NE(generateBartenderScene(o, "."), generateBartenderScene(p, "."));
}

TEST(GenerateScene, OnStandardOutputItReadsFromAnyFolder) {
  // No output folder (kvp scene generate > FILE): the model paths are
  // absolute, so the scene reads wherever the file lands.
  BartenderSceneOptions o;
  o.models_dir = test::bartenderDir();
  o.bottles = 16;  // a 16x4 bar: five places an arm
  o.arms = 4;
  const std::string text = generateBartenderScene(o, "");
  const nlohmann::json j = nlohmann::json::parse(text);
  const std::string urdf = j["robots"][0]["urdf"].get<std::string>();
  EXPECT_TRUE(std::filesystem::path(urdf).is_absolute()) << urdf;
  EXPECT_TRUE(std::filesystem::exists(urdf)) << urdf;
  auto elsewhere = test::freshDir("generated_elsewhere");
  Scene scene = Scene::fromJson(text, (elsewhere / "scene.json").string(), elsewhere.string());
  EXPECT_EQ(scene.robots().size(), 4u);
  EXPECT_EQ(scene.objects().size(), 16u);
}

}  // namespace
}  // namespace kvp

namespace kvp {
namespace {

TEST(Session, ReplansFromWhereExecutionStands) {
  auto s = sessionFor(Scene::fromFile(test::bartenderScene()));
  Reach r = reachOf(*s);
  const Scene& scene = s->scene();
  // The left arm stands at a far place holding the bottle that stood there
  // (known empty); the right arm is at home.
  std::string far = *r.left_only.begin(), bottle;
  for (const auto& o : scene.objects()) {
    if (scene.locations()[static_cast<std::size_t>(o.location)].name == far) bottle = o.name;
  }
  ASSERT_FALSE(bottle.empty());
  nlohmann::json j = nlohmann::json::parse(test::readFile(test::bartenderScene()));
  for (auto& o : j["objects"]) {
    if (o["name"] == bottle) o["attributes"] = {{"isEmptyBottle", true}};
  }
  auto mid = sessionFor(Scene::fromJson(j.dump(), "mid.json", test::bartenderDir()));
  ScenePlanRequest request;
  request.problem.arm_at = {{r.left, far}};
  request.problem.holding = {{r.left, bottle}};
  ScenePlanResult result = mid->plan(bartenderDomain(), request);  // validated and re-checked from there
  ASSERT_EQ(result.result.status, knowledge::PlanStatus::kSolved);
  EXPECT_NE(result.problem_text.find("inHand(" + bottle + ", " + r.left + ")"), std::string::npos);
  // The first motion of the left arm starts where it stands.
  const knowledge::Plan& plan = result.result.plan;
  bool seen = false;
  for (int node = plan.root; node >= 0 && !seen;) {
    const auto& n = plan.nodes[static_cast<std::size_t>(node)];
    if (n.kind == knowledge::PlanNode::Kind::kBranch) {
      node = n.on.front().second;
      continue;
    }
    if (n.kind == knowledge::PlanNode::Kind::kDone) break;
    auto m = result.node_motion.find(node);
    if (m != result.node_motion.end() && result.motions[static_cast<std::size_t>(m->second)].manipulator == r.left) {
      EXPECT_EQ(result.motions[static_cast<std::size_t>(m->second)].from, far);
      seen = true;
    }
    node = n.next;
  }
  EXPECT_TRUE(seen);
  // Names that are not in the scene are errors.
  request.problem.holding = {{"nobody", bottle}};
  EXPECT_THROW(mid->plan(bartenderDomain(), request), ValidationError);
  request.problem.holding.clear();
  request.problem.arm_at = {{r.left, "nowhere"}};
  EXPECT_THROW(mid->plan(bartenderDomain(), request), ValidationError);
}

}  // namespace
}  // namespace kvp
