// server::Executions (what the /v1/execute ... routes call) over a DdsBridge
// and the fake robot process: start, read the trace as JSON, a posted sense
// value driving the branch (no vision), one execution at a time, cancel,
// unknown ids, the robots and knowledge JSON, the objects an execution
// handles and the moves noted in its trace, and an end told only once the
// scene is brought up to date.

#include <gtest/gtest.h>

#include <future>
#include <nlohmann/json.hpp>
#include <thread>

#include "child_process.h"
#include "core/error.h"
#include "server/dds_executions.h"
#include "swing_motion.h"

namespace kvp::e2e {
namespace {

server::ExecutionRequest request(std::shared_ptr<const Scene> scene, std::shared_ptr<const ScenePlanResult> plan,
                                 std::string id, double speed) {
  server::ExecutionRequest r;
  r.scene = std::move(scene);
  r.plan = std::move(plan);
  r.plan_id = std::move(id);
  r.speed = speed;
  return r;
}

using namespace std::chrono_literals;

const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";

class ExecutionsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { scene_ = std::make_shared<const Scene>(Scene::fromFile(kScene)); }

  ActionMotion motion(const std::string& manipulator, double delta) const {
    return swingMotion(*scene_, manipulator, delta);
  }

  // senseIfEmpty(bottle0); true: pickUp by the left arm; false: done.
  std::shared_ptr<const ScenePlanResult> plan() const {
    auto s = std::make_shared<ScenePlanResult>();
    s->result.status = knowledge::PlanStatus::kSolved;
    knowledge::Plan& p = s->result.plan;
    const int done = p.addDone();
    const int pick = p.addAction("pickUp", {"robotleft", "bottle0", "far_left"}, done);
    const int branch = p.addBranch("isEmptyBottle(bottle0)", false, {{"false", done}, {"true", pick}});
    p.root = p.addAction("senseIfEmpty", {"bottle0", "far_left", "camera"}, branch);
    ScenePlanResult& r = *s;
    if constexpr (requires { r.node_motion; }) {
      r.motions.push_back(motion("robotleft", 1.0));
      r.motions.back().to = "far_left";  // where bottle0 stands: the gripper closes on it
      r.node_motion[pick] = 0;
    }
    return s;
  }

  static std::shared_ptr<const Scene> scene_;
};
std::shared_ptr<const Scene> ExecutionsTest::scene_;

// The fake robot on `domain`, a DdsBridge that hears it, and server::Executions
// over the bridge (state and sense timeouts of 5 s, for a loaded host).
struct Rig {
  explicit Rig(int domain)
      : robot({KVP_BINARY_DIR "/bin/kvp-fake-robot", "--scene", kScene, "--dds-domain", std::to_string(domain)},
              KVP_BINARY_DIR "/tests/e2e/executions_robot_" + std::to_string(domain) + ".log"),
        bridge(domain),
        executions(bridge, options()) {}
  static execution::ExecutionOptions options() {
    execution::ExecutionOptions o;
    o.state_timeout = 5.0;
    o.sense_timeout = 5.0;
    return o;
  }
  ChildProcess robot;
  server::DdsBridge bridge;
  server::Executions executions;
};

TEST_F(ExecutionsTest, PostedSenseValueDrivesTheBranchAndTheTraceIsJson) {
  Rig rig(215);
  ChildProcess& robot = rig.robot;
  server::Executions& executions = rig.executions;
  ASSERT_TRUE(rig.bridge.waitForDrivers(1, 10s)) << robot.log();

  EXPECT_THROW(executions.start(request(scene_, plan(), "p1", 0.0)), ValidationError);
  const std::string id = executions.start(request(scene_, plan(), "p1", 4.0));
  EXPECT_EQ(executions.running(), id);
  // The robots are shared: a second execution waits its turn.
  try {
    executions.start(request(scene_, plan(), "p2", 4.0));
    ADD_FAILURE() << "a second execution started";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConflict);
  }
  std::this_thread::sleep_for(50ms);
  EXPECT_THROW(executions.sense(id, "", "true"), ValidationError);
  executions.sense(id, "isEmptyBottle(bottle0)", "true");
  ASSERT_TRUE(executions.wait(id, 10s));
  const auto j = executions.json(id);
  EXPECT_EQ(j["execution_id"], id);
  EXPECT_EQ(j["plan_id"], "p1");
  ASSERT_EQ(j["state"], "succeeded") << j.dump(1) << robot.log();
  EXPECT_EQ(j["sensed"]["isEmptyBottle(bottle0)"], "true");
  bool injected = false, moved = false;
  for (const auto& e : j["trace"]) {
    injected |= e["kind"] == "sensed" && e["source"] == "injected";
    moved |= e["kind"] == "moved";
  }
  EXPECT_TRUE(injected);
  EXPECT_TRUE(moved);
  EXPECT_NE(robot.log().find("trajectory arm_left " + id + "/"), std::string::npos) << robot.log();
  try {
    executions.sense(id, "isEmptyBottle(bottle0)", "true");
    ADD_FAILURE() << "sensing an ended execution";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConflict);
  }
  EXPECT_THROW(executions.json("x99"), NotFoundError);
  EXPECT_THROW(executions.cancel("x99"), NotFoundError);

  const auto robots = executions.robotsJson();
  ASSERT_EQ(robots["robots"].size(), 2u);
  EXPECT_EQ(robots["robots"][0]["robot"], "arm_left");
  EXPECT_TRUE(robots["robots"][0]["live"].get<bool>());
  EXPECT_EQ(robots["robots"][0]["joints"].size(), 6u);
  EXPECT_EQ(executions.knowledgeJson()["objects"].size(), 0u) << "no vision on this domain";
}

TEST_F(ExecutionsTest, CancelStopsTheRobotsAndFreesThem) {
  Rig rig(216);
  ChildProcess& robot = rig.robot;
  server::Executions& executions = rig.executions;
  ASSERT_TRUE(rig.bridge.waitForDrivers(1, 10s)) << robot.log();
  const std::string id = executions.start(request(scene_, plan(), "p1", 0.5));
  executions.sense(id, "isEmptyBottle(bottle0)", "true");
  ASSERT_TRUE(robot.waitForLog("trajectory arm_left", 5s)) << robot.log();
  executions.cancel(id);
  ASSERT_TRUE(executions.wait(id, 5s));
  EXPECT_EQ(executions.state(id), execution::ExecutionState::kCancelled);
  EXPECT_TRUE(robot.waitForLog("stop arm_left " + id + "/stop/", 2s)) << robot.log();
  EXPECT_TRUE(robot.waitForLog("stop arm_right " + id + "/stop/", 2s)) << robot.log();
  EXPECT_EQ(executions.running(), "");
  const std::string next = executions.start(request(scene_, plan(), "p2", 4.0));
  EXPECT_NE(next, id);
  executions.cancel(next);
  EXPECT_TRUE(executions.wait(next, 5s));
}

TEST_F(ExecutionsTest, ItEndsOnlyOnceTheSceneIsBroughtUpToDate) {
  Rig rig(196);
  server::Executions& executions = rig.executions;
  ASSERT_TRUE(rig.bridge.waitForDrivers(1, 10s)) << rig.robot.log();
  // The scene edit after success is held until the checks below are done.
  std::promise<void> edited, release;
  std::shared_future<void> released = release.get_future().share();
  executions.onSucceeded([&](const server::Standing&, const std::map<std::string, std::string>&) {
    edited.set_value();
    released.wait();
  });
  const std::string id = executions.start(request(scene_, plan(), "p1", 4.0));
  executions.sense(id, "isEmptyBottle(bottle0)", "true");
  ASSERT_EQ(edited.get_future().wait_for(20s), std::future_status::ready) << rig.robot.log();
  // Its last step is done; until the scene is edited it is not ended to
  // anyone: it still runs, it holds the robots, a cancel finds nothing to do.
  EXPECT_EQ(executions.state(id), execution::ExecutionState::kRunning);
  EXPECT_EQ(executions.json(id)["state"], "running");
  EXPECT_EQ(executions.running(), id);
  EXPECT_FALSE(executions.cancel(id));
  EXPECT_FALSE(executions.wait(id, 10ms));
  release.set_value();
  ASSERT_TRUE(executions.wait(id, 5s));
  EXPECT_EQ(executions.state(id), execution::ExecutionState::kSucceeded);
  EXPECT_EQ(executions.json(id)["state"], "succeeded");
  EXPECT_FALSE(executions.cancel(id));
  EXPECT_EQ(executions.running(), "");
}

TEST_F(ExecutionsTest, TheObjectBeingPickedUpIsHandledAndMovesSeenMeanwhileAreTraced) {
  Rig rig(227);
  ChildProcess& robot = rig.robot;
  server::Executions& executions = rig.executions;
  ASSERT_TRUE(rig.bridge.waitForDrivers(1, 10s)) << robot.log();
  EXPECT_TRUE(executions.handledObjects().empty());
  executions.noteObjectMoved("bottle3", "no execution runs");  // nothing to record it in

  const std::string id = executions.start(request(scene_, plan(), "p1", 1.0));
  // Waiting at the sensing action: nothing in hand yet.
  std::this_thread::sleep_for(50ms);
  EXPECT_TRUE(executions.handledObjects().empty());
  executions.noteObjectMoved("bottle3", "moved 0.012 m, turned 0.0 deg, to [0.762, 0.450, 0.900] at right");
  executions.sense(id, "isEmptyBottle(bottle0)", "true");
  // The pickUp at far_left: bottle0 is the plan's from now on.
  bool handled = false;
  for (int i = 0; i < 200 && !handled; ++i) {
    handled = executions.handledObjects().count("bottle0") > 0;
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_TRUE(handled);
  EXPECT_FALSE(executions.handledObjects().count("bottle3"));
  ASSERT_TRUE(executions.wait(id, 20s));
  EXPECT_TRUE(executions.handledObjects().empty());
  const auto j = executions.json(id);
  ASSERT_EQ(j["state"], "succeeded") << j.dump(1) << robot.log();
  int moved = 0;
  for (const auto& e : j["trace"]) {
    if (e["kind"] != "object moved") continue;
    ++moved;
    EXPECT_EQ(e["text"], "bottle3");
    EXPECT_NE(e["value"].get<std::string>().find("at right"), std::string::npos) << e.dump();
  }
  EXPECT_EQ(moved, 1) << j.dump(1);
}

}  // namespace
}  // namespace kvp::e2e
