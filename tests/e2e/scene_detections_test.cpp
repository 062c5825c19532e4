// How a vision detection changes kvp-server's scene (server/scene_detections.h),
// on the bartender scene, without DDS: a known object seen elsewhere moves
// (beyond 5 mm or about 1 degree, not within), a held one does not, a pose
// onto a taken location is refused while attributes still apply, unknown
// objects are added or refused; a place the running plan has put an object
// on is taken, for moves and new objects, and a scene a replan would start
// from with two objects on one place is refused (sceneStanding); where a
// failed or cancelled execution left the arms and objects (standingAfterFault).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "kvp/scene_edit.h"
#include "server/dds_executions.h"
#include "server/scene_detections.h"

namespace kvp::e2e {
namespace {

const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";

class SceneDetections : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = std::make_unique<Scene>(Scene::fromFile(kScene, SceneOptions::withoutRobots()));
  }
  static void TearDownTestSuite() { scene_.reset(); }

  const Scene& scene() const { return *scene_; }
  const SceneObject& object(const Scene& s, const std::string& name) const {
    return s.objects().at(static_cast<std::size_t>(s.findObject(name)));
  }
  std::string locationOf(const Scene& s, const std::string& name) const {
    const int l = object(s, name).location;
    return l < 0 ? "" : s.locations()[static_cast<std::size_t>(l)].name;
  }

  // A detection of `name` at its scene pose, shifted by `offset` (m) and
  // turned by `angle` (rad) about z.
  server::ObjectInfo seen(const std::string& name, const Vec3& offset = Vec3::Zero(), double angle = 0.0) const {
    const SceneObject& o = object(scene(), name);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, Vec3::UnitZ()) * Eigen::Quaterniond(o.pose.linear()));
    const Vec3 p = o.pose.translation() + offset;
    server::ObjectInfo info;
    info.object = name;
    info.type = "bottle";
    info.sensor = "camera";
    info.pose = {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
    info.confidence = 1.0;
    return info;
  }
  server::ObjectInfo seenAt(const std::string& name, const std::string& location) const {
    server::ObjectInfo info = seen(name);
    const Vec3 p = scene().locations()[static_cast<std::size_t>(scene().findLocation(location))].pose.translation();
    info.pose.x = p.x();
    info.pose.y = p.y();
    info.pose.z = p.z();
    return info;
  }

  static std::unique_ptr<Scene> scene_;
};
std::unique_ptr<Scene> SceneDetections::scene_;

TEST_F(SceneDetections, AKnownObjectSeenAtAnotherLocationMovesThere) {
  ASSERT_EQ(locationOf(scene(), "bottle1"), "left_back");
  const server::DetectionEdit edit = server::editForDetection(scene(), seenAt("bottle1", "left"), {});
  ASSERT_TRUE(edit.scene.has_value()) << edit.refused;
  EXPECT_TRUE(edit.moved);
  EXPECT_FALSE(edit.added);
  EXPECT_TRUE(edit.refused.empty()) << edit.refused;
  EXPECT_EQ(edit.scene->version(), scene().version() + 1);
  EXPECT_EQ(locationOf(*edit.scene, "bottle1"), "left");
  const Vec3 left = scene().locations()[static_cast<std::size_t>(scene().findLocation("left"))].pose.translation();
  EXPECT_LT((object(*edit.scene, "bottle1").pose.translation() - left).norm(), 1e-9);
  EXPECT_NE(edit.change.find("at left"), std::string::npos) << edit.change;
  // The other objects stay.
  EXPECT_EQ(locationOf(*edit.scene, "bottle0"), "far_left");
}

TEST_F(SceneDetections, AMoveWithinALocationChangesThePoseAndKeepsTheLocation) {
  const server::DetectionEdit edit = server::editForDetection(scene(), seen("bottle0", Vec3(0.012, 0.0, 0.0)), {});
  ASSERT_TRUE(edit.scene.has_value()) << edit.refused;
  EXPECT_TRUE(edit.moved);
  EXPECT_EQ(locationOf(*edit.scene, "bottle0"), "far_left");
  EXPECT_NEAR(object(*edit.scene, "bottle0").pose.translation().x(),
              object(scene(), "bottle0").pose.translation().x() + 0.012, 1e-9);
}

TEST_F(SceneDetections, ATurnBeyondOneDegreeChangesThePose) {
  const server::DetectionEdit edit = server::editForDetection(scene(), seen("bottle0", Vec3::Zero(), 0.05), {});
  ASSERT_TRUE(edit.scene.has_value());
  EXPECT_TRUE(edit.moved);
  const Eigen::AngleAxisd turned(object(scene(), "bottle0").pose.linear().transpose() *
                                 object(*edit.scene, "bottle0").pose.linear());
  EXPECT_NEAR(turned.angle(), 0.05, 1e-9);
}

TEST_F(SceneDetections, WithinTheTolerancesNothingChanges) {
  for (const server::ObjectInfo& d : {seen("bottle0"), seen("bottle0", Vec3(0.004, 0.0, 0.0)),
                                      seen("bottle0", Vec3(0.0, 0.003, 0.003)), seen("bottle0", Vec3::Zero(), 0.015)}) {
    const server::DetectionEdit edit = server::editForDetection(scene(), d, {});
    EXPECT_FALSE(edit.scene.has_value()) << edit.change;
    EXPECT_FALSE(edit.moved);
    EXPECT_TRUE(edit.change.empty()) << edit.change;
    EXPECT_TRUE(edit.refused.empty()) << edit.refused;
  }
  // Just past the position tolerance, it moves.
  EXPECT_TRUE(server::editForDetection(scene(), seen("bottle0", Vec3(0.006, 0.0, 0.0)), {}).moved);
}

TEST_F(SceneDetections, AHeldObjectIsNotMovedButItsAttributesApply) {
  server::ObjectInfo d = seenAt("bottle1", "left");
  d.attributes["isEmptyBottle"] = "true";
  const server::DetectionEdit edit = server::editForDetection(scene(), d, {"bottle1"});
  ASSERT_TRUE(edit.scene.has_value());
  EXPECT_FALSE(edit.moved);
  EXPECT_EQ(locationOf(*edit.scene, "bottle1"), "left_back");
  EXPECT_EQ(object(*edit.scene, "bottle1").attributes.at("isEmptyBottle"), true);
  EXPECT_EQ(edit.change, "isEmptyBottle = true");
  // Held and nothing new to know: no change at all.
  EXPECT_FALSE(server::editForDetection(scene(), seenAt("bottle1", "left"), {"bottle1"}).scene.has_value());
}

TEST_F(SceneDetections, APoseOntoATakenLocationIsRefusedAndTheAttributesStillApply) {
  // bottle3 stands at "right" (not a rack).
  server::ObjectInfo d = seenAt("bottle0", "right");
  server::DetectionEdit edit = server::editForDetection(scene(), d, {});
  EXPECT_FALSE(edit.scene.has_value());
  EXPECT_FALSE(edit.moved);
  EXPECT_FALSE(edit.refuse_object);
  EXPECT_NE(edit.refused.find("'right' is taken by 'bottle3'"), std::string::npos) << edit.refused;
  d.attributes["isEmptyBottle"] = "false";
  edit = server::editForDetection(scene(), d, {});
  ASSERT_TRUE(edit.scene.has_value());
  EXPECT_FALSE(edit.moved);
  EXPECT_EQ(locationOf(*edit.scene, "bottle0"), "far_left");
  EXPECT_EQ(object(*edit.scene, "bottle0").attributes.at("isEmptyBottle"), false);
}

TEST_F(SceneDetections, ABadPoseOfAKnownObjectIsRefusedNotTheObject) {
  server::ObjectInfo d = seen("bottle0");
  d.pose.qw = 0.5;  // not a unit quaternion
  d.attributes["isEmptyBottle"] = "true";
  const server::DetectionEdit edit = server::editForDetection(scene(), d, {});
  ASSERT_TRUE(edit.scene.has_value());
  EXPECT_FALSE(edit.moved);
  EXPECT_FALSE(edit.refuse_object);
  EXPECT_NE(edit.refused.find("unit"), std::string::npos) << edit.refused;
  EXPECT_EQ(object(*edit.scene, "bottle0").attributes.at("isEmptyBottle"), true);
}

TEST_F(SceneDetections, UnknownObjectsAreAddedOrRefused) {
  server::ObjectInfo d = seenAt("bottle0", "handoff");
  d.object = "bottle9";
  server::DetectionEdit edit = server::editForDetection(scene(), d, {});
  ASSERT_TRUE(edit.scene.has_value()) << edit.refused;
  EXPECT_TRUE(edit.added);
  EXPECT_EQ(locationOf(*edit.scene, "bottle9"), "handoff");

  d.type = "teapot";
  edit = server::editForDetection(scene(), d, {});
  EXPECT_FALSE(edit.scene.has_value());
  EXPECT_TRUE(edit.refuse_object);
  EXPECT_NE(edit.refused.find("unknown object type 'teapot'"), std::string::npos) << edit.refused;

  d = seenAt("bottle0", "handoff");
  d.object = "9lives";
  edit = server::editForDetection(scene(), d, {});
  EXPECT_TRUE(edit.refuse_object);
  EXPECT_NE(edit.refused.find("not a planning name"), std::string::npos) << edit.refused;

  // An unknown object onto a taken location is refused.
  d = seenAt("bottle0", "right");
  d.object = "bottle8";
  edit = server::editForDetection(scene(), d, {});
  EXPECT_FALSE(edit.scene.has_value());
  EXPECT_TRUE(edit.refuse_object);
}

TEST_F(SceneDetections, AMovedObjectSaysWhereItNowStands) {
  server::DetectionEdit edit = server::editForDetection(scene(), seenAt("bottle1", "left"), {});
  ASSERT_TRUE(edit.moved) << edit.refused;
  EXPECT_EQ(edit.location, "left");
  edit = server::editForDetection(scene(), seen("bottle1", Vec3(0.0, 0.2, 0.0)), {});
  ASSERT_TRUE(edit.moved) << edit.refused;
  EXPECT_EQ(edit.location, "");  // 20 cm off left_back: no named location
  EXPECT_NE(edit.change.find("at no named location"), std::string::npos) << edit.change;
}

TEST_F(SceneDetections, APlaceTheRunningPlanHasPutAnObjectOnIsTaken) {
  // The running execution has put bottle0 at the handoff; the scene still
  // has it at far_left (the plan's moves are not scene edits).
  const std::map<std::string, std::string> plan_places{{"handoff", "bottle0"}};
  server::ObjectInfo d = seenAt("bottle1", "handoff");
  server::DetectionEdit edit = server::editForDetection(scene(), d, {}, plan_places);
  EXPECT_FALSE(edit.scene.has_value());
  EXPECT_FALSE(edit.moved);
  EXPECT_FALSE(edit.refuse_object);
  EXPECT_NE(edit.refused.find("location 'handoff' is taken by 'bottle0' (put there by the running execution)"),
            std::string::npos)
      << edit.refused;
  // Its attributes still apply, at its old place.
  d.attributes["isEmptyBottle"] = "true";
  edit = server::editForDetection(scene(), d, {}, plan_places);
  ASSERT_TRUE(edit.scene.has_value()) << edit.refused;
  EXPECT_FALSE(edit.moved);
  EXPECT_EQ(locationOf(*edit.scene, "bottle1"), "left_back");
  EXPECT_EQ(object(*edit.scene, "bottle1").attributes.at("isEmptyBottle"), true);
  // bottle0 itself seen there agrees with the plan: it moves.
  edit = server::editForDetection(scene(), seenAt("bottle0", "handoff"), {}, plan_places);
  ASSERT_TRUE(edit.moved) << edit.refused;
  EXPECT_EQ(edit.location, "handoff");
  // Elsewhere is free.
  edit = server::editForDetection(scene(), seenAt("bottle1", "left"), {}, plan_places);
  EXPECT_TRUE(edit.moved) << edit.refused;
  // A new object there is refused, but not for good.
  d = seenAt("bottle0", "handoff");
  d.object = "bottle9";
  edit = server::editForDetection(scene(), d, {}, plan_places);
  EXPECT_FALSE(edit.scene.has_value());
  EXPECT_FALSE(edit.added);
  EXPECT_FALSE(edit.refuse_object);
  EXPECT_NE(edit.refused.find("taken by 'bottle0'"), std::string::npos) << edit.refused;
}

TEST_F(SceneDetections, AReplanDoesNotStartFromTwoObjectsOnOnePlace) {
  // Vision moved bottle1 onto the handoff before the detection rules knew
  // that the plan had put bottle0 there: the scene a replan would start
  // from is refused with the reason (Executions' replanner then fails the
  // execution with it), never planned on.
  const Scene moved = withObjectPose(
      scene(), "bottle1", scene().locations()[static_cast<std::size_t>(scene().findLocation("handoff"))].pose);
  server::Standing standing;
  standing.placed["bottle0"] = "handoff";
  try {
    server::sceneStanding(moved, standing, {});
    ADD_FAILURE() << "two objects on the handoff";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConflict);
    EXPECT_NE(std::string(e.what()).find("location 'handoff' would hold both 'bottle1' and 'bottle0' (put there by "
                                         "the running plan)"),
              std::string::npos)
        << e.what();
  }
  // Elsewhere it is fine, and the dishwasher (a rack) holds several.
  standing.placed["bottle0"] = "left";
  EXPECT_EQ(locationOf(server::sceneStanding(moved, standing, {}), "bottle0"), "left");
  const Scene in_rack = withObjectPose(
      scene(), "bottle1", scene().locations()[static_cast<std::size_t>(scene().findLocation("dishwasher"))].pose);
  standing.placed["bottle0"] = "dishwasher";
  const Scene both = server::sceneStanding(in_rack, standing, {});
  EXPECT_EQ(locationOf(both, "bottle0"), "dishwasher");
  EXPECT_EQ(locationOf(both, "bottle1"), "dishwasher");
}

// pickUp(robotleft, bottle0, far_left) then putDown(robotleft, bottle0,
// handoff), each a move out, the gripper and a move back; and what a trace
// that stops in node `node` after `kinds` (of that node) left.
class FaultStanding : public SceneDetections {
 protected:
  void SetUp() override {
    knowledge::Plan& p = plan_.result.plan;
    const int done = p.addDone();
    put_ = p.addAction("putDown", {"robotleft", "bottle0", "handoff"}, done);
    pick_ = p.addAction("pickUp", {"robotleft", "bottle0", "far_left"}, put_);
    p.root = pick_;
    plan_.result.status = knowledge::PlanStatus::kSolved;
    plan_.start_at = {{"robotleft", "home"}, {"robotright", "home"}};
    for (const auto& [node, to, close] : {std::tuple{pick_, "far_left", true}, std::tuple{put_, "handoff", false}}) {
      ActionMotion m;
      m.id = static_cast<int>(plan_.motions.size());
      m.manipulator = "robotleft";
      m.robot = "arm_left";
      m.from = close ? "home" : "far_left";
      m.to = to;
      m.segments = {{MotionSegment::Kind::kMove, {}, false},
                    {MotionSegment::Kind::kGripper, {}, close},
                    {MotionSegment::Kind::kMove, {}, false}};
      plan_.node_motion[node] = m.id;
      plan_.motions.push_back(m);
    }
  }
  void add(int node, const std::vector<std::string>& kinds) {
    for (const std::string& k : kinds) {
      execution::TraceEntry e;
      e.kind = k;
      e.node = node;
      result_.trace.push_back(e);
    }
  }
  server::Standing stoppedIn(int node, const std::vector<std::string>& kinds) {
    add(node, kinds);
    add(node, {"failure"});
    return server::standingAfterFault(plan_, scene(), {}, result_);
  }

  ScenePlanResult plan_;
  execution::ExecutionResult result_;
  int pick_ = -1, put_ = -1;
};

TEST_F(FaultStanding, NothingMovedEverythingIsWhereThePlanStarted) {
  add(-1, {"failure"});
  const server::Standing st = server::standingAfterFault(plan_, scene(), {}, result_);
  EXPECT_EQ(st.arm_at, plan_.start_at);
  EXPECT_TRUE(st.holding.empty());
}

TEST_F(FaultStanding, StoppedOnItsWayTheArmIsAtNoPlace) {
  const server::Standing st = stoppedIn(pick_, {"action", "move"});
  EXPECT_FALSE(st.arm_at.count("robotleft"));
  EXPECT_EQ(st.arm_at.at("robotright"), "home");
  EXPECT_TRUE(st.holding.empty());
}

TEST_F(FaultStanding, AGripperCountsOnceTheMoveAfterItBegan) {
  EXPECT_TRUE(stoppedIn(pick_, {"action", "move", "moved", "gripper"}).holding.empty());
  result_.trace.clear();
  const server::Standing st = stoppedIn(pick_, {"action", "move", "moved", "gripper", "move"});
  EXPECT_EQ(st.holding.at("robotleft"), "bottle0");
  EXPECT_FALSE(st.arm_at.count("robotleft"));
}

TEST_F(FaultStanding, AReplanThatFoundNoPlanDoesNotHideWhatTheActionDid) {
  // A FAILED command, a replan that found nothing, then the failure.
  add(pick_, {"action", "move", "moved", "gripper", "move"});
  execution::TraceEntry replan;
  replan.kind = "replan";
  replan.node = pick_;
  replan.value = "no plan";
  result_.trace.push_back(replan);
  const server::Standing st = stoppedIn(pick_, {});
  EXPECT_EQ(st.holding.at("robotleft"), "bottle0");
  EXPECT_FALSE(st.arm_at.count("robotleft"));
}

TEST_F(FaultStanding, AfterAWholeActionTheNextOneStartsFromIt) {
  add(pick_, {"action", "move", "moved", "gripper", "move", "moved", "ended"});
  // The putDown stopped on its way out: bottle0 still in hand.
  server::Standing st = stoppedIn(put_, {"action", "move"});
  EXPECT_EQ(st.holding.at("robotleft"), "bottle0");
  EXPECT_FALSE(st.arm_at.count("robotleft"));
  // Stopped after every move of the putDown ended: put down, at the handoff.
  result_.trace.clear();
  add(pick_, {"action", "move", "moved", "gripper", "move", "moved", "ended"});
  st = stoppedIn(put_, {"action", "move", "moved", "gripper", "move", "moved"});
  EXPECT_TRUE(st.holding.empty());
  EXPECT_EQ(st.placed.at("bottle0"), "handoff");
  EXPECT_EQ(st.arm_at.at("robotleft"), "handoff");
}

}  // namespace
}  // namespace kvp::e2e
