// The bartender scenario end to end at the knowledge level: the generated
// arm loads and decomposes, and the scene's problem, with reachability from a
// geometric stand-in for the extern library (grasp candidates and inverse
// kinematics, no paths or collisions), plans the hand-off of the paper's
// Figure 6. Nothing here names a location or a bottle: the test derives which
// arm reaches what from the geometry and checks the plan against that.

#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "collision/world.h"
#include "geometry/decompose.h"
#include "geometry/mesh.h"
#include "geometry/view_cone.h"
#include "kinematics/chain.h"
#include "kinematics/forward.h"
#include "kinematics/grasp.h"
#include "kinematics/ik.h"
#include "kinematics/link_volume.h"
#include "knowledge/search/search.h"
#include "knowledge/validate.h"
#include "kvp/scene_problem.h"
#include "kvp/session.h"
#include "motion/arm_body.h"
#include "motion/arm_checker.h"
#include "test_util.h"

namespace kvp {
namespace {

using kinematics::Chain;
using kinematics::RobotModel;

// The published UR5 DH table the generator follows (d, a, alpha).
const double kDh[6][3] = {{0.089159, 0, M_PI / 2}, {0, -0.425, 0},          {0, -0.39225, 0},
                          {0.10915, 0, M_PI / 2},  {0.09465, 0, -M_PI / 2}, {0.0823, 0, 0}};

Pose dhProduct(const Eigen::VectorXd& q) {
  Pose t = Pose::Identity();
  for (int i = 0; i < 6; ++i) {
    t = t * Eigen::AngleAxisd(q[i], Vec3::UnitZ()) * Eigen::Translation3d(kDh[i][1], 0, kDh[i][0]) *
        Eigen::AngleAxisd(kDh[i][2], Vec3::UnitX());
  }
  return t;
}

TEST(BartenderArm, FollowsTheDhTableAndFitsTheClosedFormIk) {
  RobotModel model = RobotModel::fromUrdfFile(test::bartenderDir() + "/arm.urdf");
  Chain flange(model, "base_link", "gripper");  // the gripper is fixed at the flange, DH frame 6
  ASSERT_EQ(flange.dof(), 6);
  Eigen::VectorXd q(6);
  for (int k = 0; k < 20; ++k) {
    for (int i = 0; i < 6; ++i) q[i] = std::sin(1.7 * k + 0.9 * i) * 3.0;  // spread over the joint range
    Pose a = flange.fk(q), b = dhProduct(q);
    EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9);
    EXPECT_LT((a.linear() - b.linear()).norm(), 1e-9);
  }
  Chain tcp(model, "base_link", "tcp");
  EXPECT_TRUE(kinematics::UrAnalyticIk::fits(tcp));
  auto ik = kinematics::makeIkSolver(tcp);
  EXPECT_STREQ(ik->name(), "ur-analytic");
  q << 0.3, -1.2, 1.4, -1.7, -1.5, 0.4;
  auto r = ik->solve(tcp.fk(q), Eigen::VectorXd::Zero(6));
  ASSERT_TRUE(r.solved());
  EXPECT_LT(kinematics::positionError(tcp.fk(r.q), tcp.fk(q)), 1e-8);
}

TEST(BartenderArm, LinkMeshesAreNonConvexAndDecompose) {
  kinematics::UrdfOptions o;
  o.volume_builder = kinematics::makeVolumeBuilder({16, 1, kinematics::decomposingMeshLoader()});
  RobotModel model = RobotModel::fromUrdfFile(test::bartenderDir() + "/arm.urdf", o);
  std::vector<std::string> meshes;
  for (const auto& link : model.links()) {
    if (link.collision.empty()) continue;
    EXPECT_FALSE(link.volume.bodies.empty()) << link.name;
    for (const auto& shape : link.collision) {
      if (shape.kind == kinematics::CollisionShape::Kind::kMesh) meshes.push_back(shape.mesh_file);
    }
  }
  meshes.push_back(test::bartenderDir() + "/meshes/bottle.obj");
  EXPECT_GE(meshes.size(), 8u);  // six links, the gripper, the bottle
  for (const auto& file : meshes) {
    SCOPED_TRACE(file);
    geometry::LoadedMesh m = geometry::loadMesh(file);
    EXPECT_EQ(m.diagnostics.open_edges, 0u);  // closed, so volumes mean something
    EXPECT_EQ(m.diagnostics.shells, 1u);
    double volume = m.mesh.volume();
    ASSERT_GT(volume, 0) << "inside out";
    // Really non-convex: the convex hull is clearly larger than the solid.
    double hull = geometry::ConvexBody::hull(m.mesh.vertices).volume();
    EXPECT_GT(hull / volume, 1.05);
    geometry::Decomposition d = geometry::decompose(m.mesh, {}, m.diagnostics);
    EXPECT_GE(d.report.hull_count, 2u);
    EXPECT_LT(d.report.max_uncovered, 1e-9);
  }
}

TEST(Bartender, HomeConfigurationsAreFreeOfTheWorldAndTheOtherArm) {
  Scene s = Scene::fromFile(test::bartenderScene());
  kinematics::UrdfOptions o;
  o.volume_builder = kinematics::makeVolumeBuilder({16, 1, kinematics::decomposingMeshLoader()});
  std::vector<RobotModel> models;
  for (const auto& r : s.robots()) models.push_back(RobotModel::fromUrdfFile(r.urdf, o));
  for (std::size_t i = 0; i < s.robots().size(); ++i) {
    SCOPED_TRACE(s.robots()[i].name);
    collision::CollisionWorld world;
    for (const auto& ob : s.obstacles()) {
      for (const auto& sh : ob.shapes)
        world.add(collision::CollisionVolume(shapeVolume(sh, kinematics::decomposingMeshLoader())), ob.pose, ob.name);
    }
    // The other robots' links at their home configurations.
    for (std::size_t k = 0; k < s.robots().size(); ++k) {
      if (k == i) continue;
      kinematics::RobotData data(models[k]);
      kinematics::forwardKinematics(models[k], s.robots()[k].home_q, data);
      for (std::size_t l = 0; l < models[k].links().size(); ++l) {
        const auto& link = models[k].links()[l];
        if (link.volume.bodies.empty()) continue;
        world.add(collision::CollisionVolume(link.volume), s.robots()[k].base_pose * data.link_poses[l], link.name);
      }
    }
    const RobotDecl& r = s.robots()[i];
    const ManipulatorDecl& m = r.manipulators[0];
    kinematics::Manipulator arm(models[i], {m.name, m.base_link, m.tool_link, m.tool_offset},
                                manipulatorBasePose(r, m));
    motion::ArmBody body(models[i], arm, r.home_q);
    EXPECT_GE(body.parts().size(), 6u);
    motion::ArmCollisionChecker checker(body, world);
    Eigen::VectorXd home = arm.chain.fromModel(r.home_q);
    EXPECT_TRUE(checker.valid(home));
    // And the check can fail: the same arm folded down into the counter.
    Eigen::VectorXd down = home;
    down[1] = 0.6;  // shoulder lift: the upper arm swings below the mounting plane
    EXPECT_FALSE(checker.valid(down));
    EXPECT_FALSE(checker.contacts(down).empty());  // against the world, not only itself
  }
}

TEST(Bartender, TheCameraSeesEveryLocation) {
  Scene s = Scene::fromFile(test::bartenderScene());
  ASSERT_FALSE(s.sensors().empty());
  const Sensor& c = s.sensors()[0];
  geometry::ConvexBody cone = geometry::viewCone(c.fov_x, c.fov_y, c.near, c.far, c.pose);
  for (const auto& l : s.locations()) {
    // The middle of an object standing there (its grasp height) is in view.
    Vec3 p = l.pose * Vec3(0, 0, s.objectTypes()[0].grasp.height);
    EXPECT_TRUE(cone.contains(p)) << l.name;
  }
  EXPECT_FALSE(cone.contains(c.pose * Vec3(0, 0, -0.5)));  // behind the camera
}

// isReachable(l, r), as the stand-in computes it: some grasp candidate at l
// (the object type's grasp, around its axis every 30°) has IK solutions at
// its grasp, approach and retreat poses within r's joint limits.
knowledge::TableExterns geometricReachability(const Scene& s, std::map<std::string, std::set<std::string>>& reach) {
  knowledge::TableExterns t;
  t.declare("isReachable", 2);
  const ObjectType& type = s.objectTypes()[0];
  for (const auto& r : s.robots()) {
    for (const auto& m : r.manipulators) {
      kinematics::Manipulator arm = makeManipulator(r, m);
      const Chain& chain = arm.chain;
      auto ik = kinematics::makeIkSolver(chain);
      kinematics::GraspOptions g = graspOptions(type, m.gripper);
      for (const auto& l : s.locations()) {
        auto candidates = kinematics::graspCandidates(arm.base_pose.inverse() * graspFrame(l.pose, type), g);
        if (!kinematics::solveGrasps(*ik, candidates, chain.fromModel(r.home_q)).empty()) {
          t.addTrue("isReachable", {l.name, m.name});
          reach[l.name].insert(m.name);
        }
      }
    }
  }
  return t;
}

TEST(Bartender, PlansTheHandOffFromGeometricReachability) {
  Scene s = Scene::fromFile(test::bartenderScene());
  std::string domain_file = test::sourcePath("models/domains/bartender-symbolic/domain.kvp");
  knowledge::Domain domain;
  knowledge::parseInto(domain, test::readFile(domain_file), domain_file);
  knowledge::Task task = sceneTask(s, domain);
  std::map<std::string, std::set<std::string>> reach;
  knowledge::TableExterns externs = geometricReachability(s, reach);

  // The scene is laid out as issue 6 asks: locations only one arm reaches,
  // shared ones, and a dishwasher only one arm reaches.
  ASSERT_EQ(s.robots().size(), 2u);
  std::string left = s.robots()[0].manipulators[0].name, right = s.robots()[1].manipulators[0].name;
  std::set<std::string> left_only, right_only, shared;
  std::string rack;
  for (const auto& l : s.locations()) {
    const auto& who = reach[l.name];
    if (l.rack) rack = l.name;
    if (who.count(left) && who.count(right))
      shared.insert(l.name);
    else if (who.count(left))
      left_only.insert(l.name);
    else if (who.count(right))
      right_only.insert(l.name);
    else
      ADD_FAILURE() << "no arm reaches " << l.name;
  }
  ASSERT_FALSE(rack.empty());
  EXPECT_EQ(reach[rack], std::set<std::string>{right});
  EXPECT_GE(left_only.size(), 2u);
  EXPECT_GE(right_only.size(), 2u);
  EXPECT_GE(shared.size(), 1u);
  // Bottles of unknown content on the left-only side: these need the hand-off.
  std::vector<std::string> far_bottles;
  for (const auto& o : s.objects()) {
    const std::string& at = s.locations()[static_cast<std::size_t>(o.location)].name;
    if (left_only.count(at) && !o.attributes.count("isEmptyBottle")) far_bottles.push_back(o.name);
  }
  ASSERT_FALSE(far_bottles.empty());

  knowledge::GroundTask ground(task.domain, task.problem, &externs);
  knowledge::PlanResult result = knowledge::plan(ground, knowledge::SearchKind::kDepthFirst);
  ASSERT_EQ(result.status, knowledge::PlanStatus::kSolved);
  knowledge::PlanCheck check = knowledge::validatePlan(ground, result.plan);
  EXPECT_TRUE(check.valid) << check.str();

  std::vector<test::Path> all;
  test::paths(result.plan, result.plan.root, {}, all);
  ASSERT_FALSE(all.empty());
  for (const std::string& bottle : far_bottles) {
    SCOPED_TRACE(bottle);
    std::string branch = "isEmptyBottle(" + bottle + ")";
    int empty_paths = 0;
    for (const test::Path& p : all) {
      auto it = p.outcomes.find(branch);
      ASSERT_NE(it, p.outcomes.end()) << "every path senses " << bottle;
      // The moves of this bottle along the path, in order.
      std::vector<const knowledge::PlanNode*> moves;
      for (const auto* a : p.actions) {
        if ((a->action == "pickUp" || a->action == "putDown") && a->args.size() == 3 && a->args[1] == bottle) {
          moves.push_back(a);
        }
      }
      if (it->second == "false") {
        for (const auto* m : moves) EXPECT_NE(m->args[2], rack) << "a full bottle went into the rack";
        continue;
      }
      ++empty_paths;
      // Empty: left picks it, puts it where both reach, right takes it to the rack.
      ASSERT_EQ(moves.size(), 4u) << result.plan.toText();
      EXPECT_EQ(moves[0]->action, "pickUp");
      EXPECT_EQ(moves[0]->args[0], left);
      EXPECT_EQ(moves[1]->action, "putDown");
      EXPECT_EQ(moves[1]->args[0], left);
      EXPECT_TRUE(shared.count(moves[1]->args[2])) << moves[1]->args[2] << " is not a hand-off location";
      EXPECT_EQ(moves[2]->action, "pickUp");
      EXPECT_EQ(moves[2]->args[0], right);
      EXPECT_EQ(moves[2]->args[2], moves[1]->args[2]);
      EXPECT_EQ(moves[3]->action, "putDown");
      EXPECT_EQ(moves[3]->args[0], right);
      EXPECT_EQ(moves[3]->args[2], rack);
    }
    EXPECT_GT(empty_paths, 0);
  }
}

TEST(Bartender, WithoutTheSharedLocationTheFarBottlesCannotBeCleared) {
  // Reachability of the shared locations taken away: an empty far-left bottle
  // can no longer reach the rack, so no plan exists for the unknown bottles.
  Scene full = Scene::fromFile(test::bartenderScene());
  std::map<std::string, std::set<std::string>> reach;
  geometricReachability(full, reach);
  // Keep the bottles only one arm reaches whose content is unknown (a small
  // problem: the search proves there is no plan by exhausting it).
  nlohmann::json j = nlohmann::json::parse(test::readFile(test::bartenderScene()));
  nlohmann::json kept = nlohmann::json::array();
  std::string left = full.robots()[0].manipulators[0].name;
  for (const auto& o : j["objects"]) {
    const auto& who = reach[o["at"].get<std::string>()];
    if (who == std::set<std::string>{left} && !o.contains("attributes")) kept.push_back(o);
  }
  ASSERT_FALSE(kept.empty());
  j["objects"] = kept;
  Scene s = Scene::fromJson(j.dump(), "scene.json", test::bartenderDir());
  std::string domain_file = test::sourcePath("models/domains/bartender-symbolic/domain.kvp");
  knowledge::Domain domain;
  knowledge::parseInto(domain, test::readFile(domain_file), domain_file);
  knowledge::Task task = sceneTask(s, domain);
  {
    // With the hand-off location the same problem is solved.
    knowledge::TableExterns all = geometricReachability(s, reach);
    knowledge::GroundTask ground(task.domain, task.problem, &all);
    EXPECT_EQ(knowledge::plan(ground, knowledge::SearchKind::kDepthFirst).status, knowledge::PlanStatus::kSolved);
  }
  knowledge::TableExterns cut;
  cut.declare("isReachable", 2);
  int removed = 0;
  for (const auto& [location, who] : reach) {
    if (who.size() > 1) {
      ++removed;
      continue;
    }
    for (const auto& m : who) cut.addTrue("isReachable", {location, m});
  }
  ASSERT_GT(removed, 0);
  knowledge::GroundTask ground(task.domain, task.problem, &cut);
  knowledge::PlanResult result = knowledge::plan(ground, knowledge::SearchKind::kDepthFirst);
  EXPECT_EQ(result.status, knowledge::PlanStatus::kUnsolvable);
}

}  // namespace
}  // namespace kvp
