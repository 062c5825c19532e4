// Executor against in-memory ports (fake_ports.h): plans built by hand on the
// bartender scene's two arms, with the faults the issue names.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <thread>

#include "core/error.h"
#include "execution/executor.h"
#include "execution/start_waits.h"
#include "fake_ports.h"

namespace kvp::execution {
namespace {

using knowledge::Plan;
using test::FakeRobots;
using test::FakeVision;

class ExecutorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = std::make_shared<const Scene>(Scene::fromFile(KVP_SOURCE_DIR "/models/bartender/scene.json"));
  }

  void SetUp() override {
    for (const RobotDecl& r : scene_->robots()) {
      const kinematics::Manipulator m = makeManipulator(r, r.manipulators.front());
      home_[r.manipulators.front().name] = m.chain.fromModel(r.home_q);
      names_[r.manipulators.front().name] = m.chain.jointNames();
      robots_.addRobot(r.name, m.chain.jointNames(), m.chain.fromModel(r.home_q));
    }
    options_.speed = 4.0;  // motions of ~0.2 s
    options_.timeout_margin = 0.3;
    options_.state_timeout = 0.2;
    options_.sense_timeout = 0.5;
  }

  // home -> home + delta on the first joint, gripper, back home.
  ActionMotion motion(const std::string& manipulator, double delta = 0.2, bool close = true) const {
    ActionMotion m;
    m.manipulator = manipulator;
    m.robot = manipulator == "robotleft" ? "arm_left" : "arm_right";
    m.joint_names = names_.at(manipulator);
    Eigen::VectorXd out = home_.at(manipulator);
    out[0] += delta;
    m.segments.push_back({MotionSegment::Kind::kMove, {home_.at(manipulator), out}, false});
    m.segments.push_back({MotionSegment::Kind::kGripper, {}, close});
    m.segments.push_back({MotionSegment::Kind::kMove, {out, home_.at(manipulator)}, false});
    return m;
  }

  // pickUp by the left arm, then putDown by the right one.
  ExecutablePlan linear() const {
    ExecutablePlan p;
    const int done = p.plan.addDone();
    const int put = p.plan.addAction("putDown", {"robotright", "bottle0", "handoff"}, done);
    const int pick = p.plan.addAction("pickUp", {"robotleft", "bottle0", "l0"}, put);
    p.plan.root = pick;
    p.motions[pick] = motion("robotleft");
    p.motions[put] = motion("robotright", -0.2, false);
    return p;
  }

  // senseIfEmpty(bottle0, l0); branch: true -> pickUp by the left arm, false -> done.
  ExecutablePlan branching() const {
    ExecutablePlan p;
    const int done = p.plan.addDone();
    const int pick = p.plan.addAction("pickUp", {"robotleft", "bottle0", "l0"}, done);
    const int branch = p.plan.addBranch("isEmptyBottle(bottle0)", false, {{"false", done}, {"true", pick}});
    p.plan.root = p.plan.addAction("senseIfEmpty", {"bottle0", "l0"}, branch);
    p.motions[pick] = motion("robotleft");
    return p;
  }

  static std::shared_ptr<const Scene> scene_;
  std::map<std::string, Eigen::VectorXd> home_;
  std::map<std::string, std::vector<std::string>> names_;
  FakeRobots robots_;
  FakeVision vision_;
  ExecutionOptions options_;
};
std::shared_ptr<const Scene> ExecutorTest::scene_;

int count(const ExecutionResult& r, const std::string& kind) {
  int n = 0;
  for (const TraceEntry& e : r.trace) n += e.kind == kind;
  return n;
}

TEST_F(ExecutorTest, LinearPlanMovesBothArmsAndReturnsHome) {
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(linear(), "e1");
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_EQ(robots_.motions("arm_left"), 2);
  EXPECT_EQ(robots_.motions("arm_right"), 2);
  ASSERT_EQ(robots_.grippers().size(), 2u);
  EXPECT_TRUE(robots_.grippers()[0].close);
  EXPECT_FALSE(robots_.grippers()[1].close);
  EXPECT_EQ(robots_.stops("arm_left") + robots_.stops("arm_right"), 0);
  EXPECT_LT((robots_.q("arm_left") - home_["robotleft"]).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(count(r, "move"), 4);
  EXPECT_EQ(count(r, "moved"), 4);
  // Quintic trajectories: rest to rest, timed from 0, scaled by speed.
  const TrajectoryCommand first = robots_.received().front();
  EXPECT_EQ(first.points.front().time, 0.0);
  EXPECT_LT(first.points.back().velocity.norm(), 1e-9);
  EXPECT_LT(first.points.back().time, 0.5);

  const auto j = toJson(r);
  EXPECT_EQ(j["state"], "succeeded");
  EXPECT_EQ(j["trace"].front()["kind"], "action");
  EXPECT_EQ(j["trace"].front()["text"], "pickUp(robotleft, bottle0, l0)");
  double last = -1;
  for (const auto& e : j["trace"]) {
    EXPECT_GE(e["t"].get<double>(), last);
    last = e["t"].get<double>();
  }
}

TEST_F(ExecutorTest, BranchFollowsTheDetectedAttribute) {
  for (const std::string value : {"true", "false"}) {
    FakeRobots robots;
    robots.addRobot("arm_left", names_["robotleft"], home_["robotleft"]);
    FakeVision vision;
    vision.attributes[{"bottle0", "isEmptyBottle"}] = value == "true" ? "True" : "false";
    Executor executor(scene_, robots, &vision, options_);
    const ExecutionResult r = executor.run(branching());
    ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
    EXPECT_EQ(r.sensed.at("isEmptyBottle(bottle0)"), value);
    EXPECT_EQ(robots.motions("arm_left"), value == "true" ? 2 : 0) << value;
    EXPECT_TRUE(vision.requests.empty()) << "a detection answered, no request needed";
  }
}

TEST_F(ExecutorTest, BranchFollowsASenseRequestWhenNoDetectionAnswers) {
  vision_.truth["isEmptyBottle(bottle0)"] = "true";
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(branching());
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  ASSERT_EQ(vision_.requests.size(), 1u);
  EXPECT_EQ(robots_.motions("arm_left"), 2);
  EXPECT_EQ(count(r, "sense request"), 1);
}

TEST_F(ExecutorTest, InjectedValueDrivesTheBranchWithoutVision) {
  Executor executor(scene_, robots_, nullptr, options_);
  std::thread poster([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    executor.injectSense("isEmptyBottle(bottle0)", " FALSE ");
  });
  const ExecutionResult r = executor.run(branching());
  poster.join();
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_EQ(r.sensed.at("isEmptyBottle(bottle0)"), "false");
  EXPECT_EQ(robots_.motions("arm_left"), 0);
  bool injected = false;
  for (const TraceEntry& e : r.trace) injected |= e.kind == "sensed" && e.source == "injected";
  EXPECT_TRUE(injected);
  EXPECT_THROW(executor.injectSense("isEmptyBottle(bottle0)", "  "), ValidationError);
}

TEST_F(ExecutorTest, NotedEventsJoinTheTraceOnlyWhileRunning) {
  Executor executor(scene_, robots_, nullptr, options_);
  TraceEntry early;
  early.kind = "object moved";
  early.text = "before";
  executor.note(early);  // not running yet: dropped
  const ExecutablePlan plan = branching();
  std::thread outside([&] {
    // At the sensing action, where the walk waits for the injected value.
    while (executor.snapshot().current_node != plan.plan.root)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    TraceEntry e;
    e.kind = "object moved";
    e.text = "bottle3";
    e.value = "moved 0.012 m";
    executor.note(e);
    executor.injectSense("isEmptyBottle(bottle0)", "false");
  });
  const ExecutionResult r = executor.run(plan);
  outside.join();
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  ASSERT_EQ(count(r, "object moved"), 1);
  for (const TraceEntry& e : r.trace) {
    if (e.kind != "object moved") continue;
    EXPECT_EQ(e.text, "bottle3");
    EXPECT_EQ(e.value, "moved 0.012 m");
    EXPECT_EQ(e.node, plan.plan.root);  // the walk stood at the sensing action
    EXPECT_GT(e.stamp_ns, 0u);
    EXPECT_GE(e.t, 0.0);
  }
  TraceEntry late;
  late.kind = "object moved";
  executor.note(late);  // ended: dropped
  EXPECT_EQ(executor.snapshot().result.trace.size(), r.trace.size());
}

TEST_F(ExecutorTest, NoSensedValueFailsAfterTheTimeout) {
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(branching());
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("no value for isEmptyBottle(bottle0)"), std::string::npos) << r.reason;
}

TEST_F(ExecutorTest, SensedValueOutsideTheBranchesFails) {
  vision_.attributes[{"bottle0", "isEmptyBottle"}] = "maybe";
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(branching());
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("'maybe'"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("expected false, true"), std::string::npos) << r.reason;
}

TEST_F(ExecutorTest, RobotThatStopsMidMotionFailsTheExecutionAndStopsTheOtherArm) {
  robots_.faults.drop_after = 0.05;
  robots_.faults.drop_robot = "arm_left";
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(linear());
  ASSERT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("robot arm_left: no joint state for"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("dropped out"), std::string::npos) << r.reason;
  EXPECT_EQ(robots_.stops("arm_right"), 1);
  EXPECT_EQ(robots_.motions("arm_right"), 0);
  EXPECT_LT(r.duration, 1.0);
}

TEST_F(ExecutorTest, RejectedTrajectoryFailsCleanlyWithoutReplanning) {
  robots_.faults.reject_nth = 1;
  int replans = 0;
  Executor executor(scene_, robots_, &vision_, options_);
  executor.setReplanner([&](const ReplanRequest&) -> std::optional<ExecutablePlan> {
    ++replans;
    return linear();
  });
  const ExecutionResult r = executor.run(linear());
  ASSERT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("REJECTED: joint limits"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("pickUp(robotleft, bottle0, l0)"), std::string::npos) << r.reason;
  EXPECT_EQ(replans, 0);
  EXPECT_EQ(robots_.stops("arm_left"), 1);
  EXPECT_EQ(robots_.stops("arm_right"), 1);
  EXPECT_TRUE(robots_.grippers().empty());
}

TEST_F(ExecutorTest, StrayingFromThePathFails) {
  robots_.faults.stray = 0.3;
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(linear());
  ASSERT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("strayed"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("shoulder_pan"), std::string::npos) << r.reason;
}

TEST_F(ExecutorTest, StalledRobotTimesOut) {
  robots_.faults.stall_after = 0.02;
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(linear());
  ASSERT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("no SUCCEEDED"), std::string::npos) << r.reason;
}

TEST_F(ExecutorTest, FailedActionIsReplannedAndEveryReplanRecorded) {
  robots_.faults.fail_nth = 1;
  std::vector<ReplanRequest> requests;
  Executor executor(scene_, robots_, &vision_, options_);
  executor.setReplanner([&](const ReplanRequest& q) -> std::optional<ExecutablePlan> {
    requests.push_back(q);
    // The arm stopped part way out: the new plan moves it home from there.
    ExecutablePlan p;
    const int done = p.plan.addDone();
    p.plan.root = p.plan.addAction("park", {"robotleft"}, done);
    ActionMotion m = motion("robotleft");
    const auto& state = q.robots.at("arm_left");
    Eigen::VectorXd here = Eigen::Map<const Eigen::VectorXd>(state.positions.data(), 6);
    m.segments = {{MotionSegment::Kind::kMove, {here, home_.at("robotleft")}, false}};
    p.motions[p.plan.root] = m;
    return p;
  });
  const ExecutionResult r = executor.run(linear());
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_NE(requests[0].reason.find("FAILED: collision detected"), std::string::npos) << requests[0].reason;
  EXPECT_EQ(r.replans, 1);
  EXPECT_EQ(count(r, "replan"), 1);
  EXPECT_LT((robots_.q("arm_left") - home_["robotleft"]).cwiseAbs().maxCoeff(), 1e-6);
}

TEST_F(ExecutorTest, FailedActionWithReplanningOffFails) {
  robots_.faults.fail_nth = 1;
  options_.replan_on_failure = false;
  Executor executor(scene_, robots_, &vision_, options_);
  executor.setReplanner([&](const ReplanRequest&) -> std::optional<ExecutablePlan> { return linear(); });
  const ExecutionResult r = executor.run(linear());
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_EQ(r.replans, 0);
}

TEST_F(ExecutorTest, NewObjectTriggersAReplan) {
  vision_.see("bottle0");  // known to the scene: no replan
  std::vector<std::string> new_objects;
  Executor executor(scene_, robots_, &vision_, options_);
  executor.setReplanner([&](const ReplanRequest& q) -> std::optional<ExecutablePlan> {
    new_objects = q.new_objects;
    ExecutablePlan p;
    p.plan.root = p.plan.addAction("pickUp", {"robotright", "bottle9", "handoff"}, p.plan.addDone());
    p.motions[p.plan.root] = motion("robotright");
    return p;
  });
  std::thread appear([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    vision_.see("bottle9");
  });
  const ExecutionResult r = executor.run(linear());
  appear.join();
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_EQ(new_objects, std::vector<std::string>{"bottle9"});
  EXPECT_EQ(r.replans, 1);
  bool recorded = false;
  for (const TraceEntry& e : r.trace) recorded |= e.kind == "replan" && e.text == "new object bottle9";
  EXPECT_TRUE(recorded);
}

// Runs `plan` (branching()); once the walk waits at its sensing action, on
// another thread: replanFor(`moved`) (its answer in `due`), then the value
// `empty` for bottle0.
ExecutionResult runWithAMoveAtTheRoot(Executor& executor, const ExecutablePlan& plan, const std::string& moved,
                                      const std::string& empty, bool& due) {
  std::thread outside([&] {
    while (executor.snapshot().current_node != plan.plan.root)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    due = executor.replanFor(moved);
    executor.injectSense("isEmptyBottle(bottle0)", empty);
  });
  ExecutionResult r;
  try {
    r = executor.run(plan);
  } catch (...) {
    outside.join();
    throw;
  }
  outside.join();
  return r;
}

TEST_F(ExecutorTest, AKnownObjectMovedTriggersAReplanBeforeTheNextNode) {
  Executor executor(scene_, robots_, nullptr, options_);
  EXPECT_FALSE(executor.replanFor("bottle3"));  // not running
  ReplanRequest asked;
  executor.setReplanner([&](const ReplanRequest& q) -> std::optional<ExecutablePlan> {
    asked = q;
    ExecutablePlan p;
    p.plan.root = p.plan.addAction("pickUp", {"robotright", "bottle3", "left"}, p.plan.addDone());
    p.motions[p.plan.root] = motion("robotright");
    return p;
  });
  const ExecutablePlan plan = branching();
  bool due = false;
  const ExecutionResult r = runWithAMoveAtTheRoot(executor, plan, "bottle3", "true", due);
  EXPECT_TRUE(due);
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_EQ(r.replans, 1);
  EXPECT_EQ(asked.moved_objects, std::vector<std::string>{"bottle3"});
  EXPECT_TRUE(asked.new_objects.empty());
  EXPECT_EQ(asked.sensed.at("isEmptyBottle(bottle0)"), "true");
  EXPECT_EQ(asked.node, plan.plan.nodes[static_cast<std::size_t>(plan.plan.root)].next);  // the branch after it
  bool recorded = false;
  for (const TraceEntry& e : r.trace) recorded |= e.kind == "replan" && e.text == "object moved bottle3";
  EXPECT_TRUE(recorded);
  // The new plan ran, not the old branch's pickUp by the left arm.
  EXPECT_EQ(robots_.motions("arm_left"), 0);
  EXPECT_EQ(robots_.motions("arm_right"), 2);
}

TEST_F(ExecutorTest, AMoveWithoutAReplannerIsOnlyNoted) {
  Executor executor(scene_, robots_, nullptr, options_);
  const ExecutablePlan plan = branching();
  bool due = true;
  const ExecutionResult r = runWithAMoveAtTheRoot(executor, plan, "bottle3", "false", due);
  EXPECT_FALSE(due);
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_EQ(r.replans, 0);
  EXPECT_EQ(count(r, "replan"), 0);
}

TEST_F(ExecutorTest, AMoveTheReplannerCannotPlanForFailsWithTheReason) {
  // The server's replanner throws when the scene it would plan on puts two
  // objects on one place: the execution fails with that reason, run()
  // returns (nothing escapes the execution's thread).
  Executor executor(scene_, robots_, nullptr, options_);
  executor.setReplanner([](const ReplanRequest&) -> std::optional<ExecutablePlan> {
    throw Error(ErrorCode::kConflict, "location 'handoff' would hold both 'bottle1' and 'bottle0'");
  });
  const ExecutablePlan plan = branching();
  bool due = false;
  ExecutionResult r;
  EXPECT_NO_THROW(r = runWithAMoveAtTheRoot(executor, plan, "bottle1", "true", due));
  EXPECT_TRUE(due);
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("cannot replan for moved object bottle1 (replanner failed: location 'handoff' would hold "
                          "both 'bottle1' and 'bottle0')"),
            std::string::npos)
      << r.reason;
  EXPECT_EQ(robots_.motions("arm_left"), 0);  // the old plan's pickUp did not run
}

TEST_F(ExecutorTest, CancelStopsEveryRobot) {
  Executor executor(scene_, robots_, &vision_, options_);
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    executor.cancel();
  });
  const ExecutionResult r = executor.run(linear());
  canceller.join();
  EXPECT_EQ(r.state, ExecutionState::kCancelled);
  EXPECT_EQ(robots_.stops("arm_left"), 1);
  EXPECT_EQ(robots_.stops("arm_right"), 1);
  EXPECT_EQ(executor.snapshot().result.state, ExecutionState::kCancelled);
}

TEST_F(ExecutorTest, RobotWithoutStateFailsBeforeMoving) {
  FakeRobots only_right;
  only_right.addRobot("arm_right", names_["robotright"], home_["robotright"]);
  Executor executor(scene_, only_right, &vision_, options_);
  const ExecutionResult r = executor.run(linear());
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("robot arm_left: no joint state"), std::string::npos) << r.reason;
  EXPECT_EQ(only_right.motions("arm_right"), 0);
}

TEST_F(ExecutorTest, RobotAwayFromThePlannedStartFails) {
  Eigen::VectorXd away = home_["robotleft"];
  away[2] += 0.5;
  robots_.addRobot("arm_left", names_["robotleft"], away);
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(linear());
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("from the planned start (joint elbow)"), std::string::npos) << r.reason;
}

// The right arm's first motion comes second, but the left arm must not move
// toward a plan the right arm cannot start: every arm is checked first.
TEST_F(ExecutorTest, AnArmAwayFromWhereThePlanStartsItStopsTheExecutionBeforeAnythingMoves) {
  Eigen::VectorXd away = home_["robotright"];
  away[1] -= 0.4;
  robots_.addRobot("arm_right", names_["robotright"], away);
  ExecutablePlan p = linear();
  for (auto& [node, m] : p.motions) m.from = "home";
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(p);
  EXPECT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("robot arm_right is 0.4 from the planned start"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("the plan starts robotright at home"), std::string::npos) << r.reason;
  EXPECT_EQ(robots_.motions("arm_left"), 0);
  EXPECT_EQ(count(r, "action"), 0);
}

TEST_F(ExecutorTest, BadInputIsAValidationError) {
  ExecutablePlan p = linear();
  p.motions.begin()->second.manipulator = "robotmiddle";
  Executor executor(scene_, robots_, &vision_, options_);
  EXPECT_THROW(executor.run(p), ValidationError);
  p = linear();
  p.motions.begin()->second.robot = "arm_left";  // the motion of robotright
  EXPECT_THROW(executor.run(p), ValidationError);
  ExecutionOptions bad = options_;
  bad.speed = 0;
  EXPECT_THROW(Executor(scene_, robots_, &vision_, bad), ValidationError);
  bad = options_;
  bad.path_tolerance = std::nan("");
  EXPECT_THROW(Executor(scene_, robots_, &vision_, bad), ValidationError);
}

// Gives `node` the motion `m` in a scene plan result, whichever shape
// kvp/session.h has (shared motions with node_motion, or ActionMotion::node).
template <class Result, class Motion>
void addMotion(Result& s, int node, Motion m) {
  if constexpr (requires { s.node_motion; }) {
    s.motions.push_back(m);
    s.node_motion[node] = static_cast<int>(s.motions.size()) - 1;
  } else {
    m.node = node;
    s.motions.push_back(m);
  }
}

// Arms at once: two independent pickUps, one per arm, and a schedule of
// them given by hand (kvp/schedule.h; the scheduler's own tests are in
// tests/engine/kvp).
class ArmsAtOnce : public ExecutorTest {
 protected:
  void SetUp() override {
    ExecutorTest::SetUp();
    const int done = plan_.plan.addDone();
    right_ = plan_.plan.addAction("pickUp", {"robotright", "bottle1", "r0"}, done);
    left_ = plan_.plan.addAction("pickUp", {"robotleft", "bottle0", "l0"}, right_);
    plan_.plan.root = left_;
    plan_.motions[left_] = motion("robotleft");
    plan_.motions[right_] = motion("robotright", -0.2);
  }
  // One branch: (node, arm, start, end, timed_with) in plan order.
  struct Placed {
    int node;
    std::string arm;
    double start, end;
    std::vector<int> timed_with;
  };
  void schedule(const std::vector<Placed>& actions, double slack = 0.25) {
    Schedule s;
    s.slack = slack;
    BranchSchedule b;
    for (const Placed& p : actions) {
      ScheduledAction a;
      a.node = p.node, a.arm = p.arm, a.start = p.start, a.end = p.end, a.timed_with = p.timed_with;
      b.actions.push_back(a);
      b.makespan = std::max(b.makespan, p.end);
      b.sequential += p.end - p.start;
    }
    s.branches.push_back(b);
    s.branch_count = 1;
    plan_.schedule = s;
  }
  // A motion's moves as the executor times them (plan time).
  double seconds(const ActionMotion& m) const {
    const RobotDecl& r = scene_->robots()[static_cast<std::size_t>(scene_->findManipulator(m.manipulator)->first)];
    const kinematics::Manipulator arm = makeManipulator(r, r.manipulators.front());
    double total = 0;
    for (const MotionSegment& seg : m.segments)
      if (seg.kind == MotionSegment::Kind::kMove)
        total += motion::quinticTrajectory(arm.chain, seg.path, options_.trajectory).duration();
    return total;
  }
  // The trace time of `kind` ("action": it started, "ended") of `node`.
  static double at(const ExecutionResult& r, const std::string& kind, int node) {
    for (const TraceEntry& e : r.trace)
      if (e.kind == kind && e.node == node) return e.t;
    ADD_FAILURE() << "no " << kind << " of node " << node;
    return -1;
  }
  ExecutablePlan plan_;
  int left_ = -1, right_ = -1;
};

TEST_F(ArmsAtOnce, OverlapWhereTheScheduleHasThemTogether) {
  schedule({{left_, "robotleft", 0, 1, {}}, {right_, "robotright", 0, 1, {}}});
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(plan_);
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_LT(at(r, "action", right_), at(r, "ended", left_)) << "the right arm started while the left one worked";
  EXPECT_LT(at(r, "action", left_), at(r, "ended", right_));
  EXPECT_GT(r.sequential_duration, 0.0);
  EXPECT_LT(r.makespan, r.sequential_duration) << r.makespan << " vs " << r.sequential_duration;
  const auto j = toJson(r);
  EXPECT_DOUBLE_EQ(j["makespan"].get<double>(), r.makespan);
  EXPECT_DOUBLE_EQ(j["sequential_duration"].get<double>(), r.sequential_duration);
  EXPECT_EQ(count(r, "ended"), 2);
}

TEST_F(ArmsAtOnce, WithoutAScheduleOneActionAtATime) {
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(plan_);
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_GE(at(r, "action", right_), at(r, "ended", left_));
  EXPECT_GE(r.makespan, r.sequential_duration - 1e-6) << "one at a time: nothing overlaps";
}

TEST_F(ArmsAtOnce, AnOrderOfTheScheduleHoldsAgainstPlanOrder) {
  // The right arm's action, later in plan order, goes first; the left one waits for its end.
  schedule({{left_, "robotleft", 1, 2, {}}, {right_, "robotright", 0, 1, {}}});
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(plan_);
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  EXPECT_GE(at(r, "action", left_), at(r, "ended", right_));
  EXPECT_LT(at(r, "action", right_), at(r, "action", left_));
}

TEST_F(ArmsAtOnce, ATimedPairStartsAtItsPlannedOffsetAndKeepsIt) {
  // The right arm starts 40 % into the left arm's action, as the schedule
  // has it from the motions' own times; a wide slack so that a loaded
  // machine still starts it within the window.
  const double left = seconds(plan_.motions[left_]), right = seconds(plan_.motions[right_]);
  const double offset = 0.4 * left;
  schedule({{left_, "robotleft", 0, left, {}}, {right_, "robotright", offset, offset + right, {left_}}}, 1.0);
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(plan_);
  ASSERT_EQ(r.state, ExecutionState::kSucceeded) << r.reason;
  const double started = at(r, "action", right_) - at(r, "action", left_);
  EXPECT_GE(started, offset / options_.speed - 1e-6);
  EXPECT_LT(at(r, "action", right_), at(r, "ended", left_)) << "the timed overlap was not kept";
}

TEST_F(ArmsAtOnce, ATimedPairOutOfStepIsStopped) {
  // The schedule has the left arm three times faster than it moves: the
  // right arm, timed against it, gets ahead by more than the slack.
  const double left = seconds(plan_.motions[left_]), right = seconds(plan_.motions[right_]);
  schedule({{left_, "robotleft", 0, left / 3, {}}, {right_, "robotright", 0.01, 0.01 + right, {left_}}}, 0.05);
  options_.replan_on_failure = false;
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(plan_);
  ASSERT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("lost its timing"), std::string::npos) << r.reason;
  EXPECT_EQ(robots_.stops("arm_left"), 1);
  EXPECT_EQ(robots_.stops("arm_right"), 1);
}

TEST_F(ArmsAtOnce, AFaultOnOneArmStopsTheOtherInTheMiddleOfItsAction) {
  schedule({{left_, "robotleft", 0, 1, {}}, {right_, "robotright", 0, 1, {}}});
  robots_.faults.stall_after = 0.05;  // both freeze; the first to time out fails the execution
  robots_.faults.drop_after = 0.05;
  robots_.faults.drop_robot = "arm_left";
  options_.replan_on_failure = false;
  Executor executor(scene_, robots_, &vision_, options_);
  const ExecutionResult r = executor.run(plan_);
  ASSERT_EQ(r.state, ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("arm_left"), std::string::npos) << r.reason;
  EXPECT_EQ(robots_.stops("arm_left"), 1);
  EXPECT_EQ(robots_.stops("arm_right"), 1);
  EXPECT_EQ(robots_.motions("arm_right"), 1) << "the right arm was under way, and nothing moved after the stop";
  EXPECT_EQ(count(r, "ended"), 0);
  EXPECT_GE(at(r, "action", right_), 0.0);
}

TEST(StartWaits, FromTheScheduleWhereItRunsThroughTheWalkElseOneAtATime) {
  // Nodes 5, 6, 7 on the walk; the schedule's branch knows 5 and 6 only.
  Schedule s;
  BranchSchedule b;
  ScheduledAction a5, a6;
  a5.node = 5, a5.start = 1, a5.end = 2;
  a6.node = 6, a6.start = 0, a6.end = 1;
  b.actions = {a5, a6};
  s.branches.push_back(b);
  const std::vector<StartWaits> w = startWaits(&s, {5, 6, 7});
  ASSERT_EQ(w.size(), 3u);
  EXPECT_TRUE(w[0].scheduled);
  EXPECT_EQ(w[0].ended, (std::vector<std::size_t>{1})) << "5 waits for 6, which ends when 5 starts";
  EXPECT_TRUE(w[1].ended.empty());
  EXPECT_FALSE(w[2].scheduled);
  EXPECT_EQ(w[2].ended, (std::vector<std::size_t>{0, 1}));
  // No schedule, or one of another walk: every earlier action.
  for (const Schedule* none : {static_cast<const Schedule*>(nullptr), static_cast<const Schedule*>(&s)}) {
    const std::vector<StartWaits> seq = startWaits(none, {9, 5});
    EXPECT_FALSE(seq[1].scheduled);
    EXPECT_EQ(seq[1].ended, (std::vector<std::size_t>{0}));
  }
  // Two instants at once (sensing): the earlier in plan order first, no cycle.
  a5.end = a5.start = a6.end = a6.start = 3;
  s.branches[0].actions = {a5, a6};
  const std::vector<StartWaits> tie = startWaits(&s, {5, 6});
  EXPECT_TRUE(tie[0].ended.empty());
  EXPECT_EQ(tie[1].ended, (std::vector<std::size_t>{0}));
  // Past the walk (a branch not sensed yet): an action the schedule has
  // ending before this one starts, or a timed partner, holds it.
  a5.start = 1, a5.end = 2, a6.start = 0, a6.end = 1;
  s.branches[0].actions = {a5, a6};
  EXPECT_TRUE(startWaits(&s, {5})[0].hold);
  a6.start = 1.5, a6.end = 3, a6.timed_with = {};
  a5.timed_with = {6};
  s.branches[0].actions = {a5, a6};
  EXPECT_TRUE(startWaits(&s, {5})[0].hold);
  a5.timed_with = {};
  s.branches[0].actions = {a5, a6};
  EXPECT_FALSE(startWaits(&s, {5})[0].hold) << "6 starts after 5: it waits for 5, not 5 for it";
  // A timed partner and its offset.
  a5.start = 0, a5.end = 2, a6.start = 0.5, a6.end = 1.5, a6.timed_with = {5};
  s.branches[0].actions = {a5, a6};
  const std::vector<StartWaits> timed = startWaits(&s, {5, 6});
  ASSERT_EQ(timed[1].timed.size(), 1u);
  EXPECT_EQ(timed[1].timed[0].position, 0u);
  EXPECT_DOUBLE_EQ(timed[1].timed[0].offset, 0.5);
  EXPECT_TRUE(timed[1].ended.empty());
}

TEST_F(ExecutorTest, FromScenePlanGivesEachActionNodeItsMotion) {
  ScenePlanResult s;
  ExecutablePlan l = linear();
  s.result.plan = l.plan;
  for (const auto& [node, m] : l.motions) addMotion(s, node, m);
  const ExecutablePlan p = ExecutablePlan::fromScenePlan(s);
  ASSERT_EQ(p.motions.size(), 2u);
  for (const auto& [node, m] : l.motions) EXPECT_EQ(p.motions.at(node).manipulator, m.manipulator);
  addMotion(s, 0, l.motions.begin()->second);  // the done node
  EXPECT_THROW(ExecutablePlan::fromScenePlan(s), ValidationError);
}

}  // namespace
}  // namespace kvp::execution
