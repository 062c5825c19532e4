// DDS end to end: the fake robot and fake vision as processes on a private
// DDS domain (one per test), driven through kvp_dds and by the Executor over
// the server's DdsBridge. Figures (latencies) are printed, never asserted.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <thread>

#include "child_process.h"
#include "dds/dds.h"
#include "execution/executor.h"
#include "server/dds_bridge.h"
#include "swing_motion.h"

namespace kvp::e2e {
namespace {

using namespace std::chrono_literals;

const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";
const std::string kBin = KVP_BINARY_DIR "/bin/";

std::string tempFile(const std::string& name) { return std::string(KVP_BINARY_DIR) + "/tests/e2e/" + name; }

ChildProcess fakeRobot(int domain, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv{kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", std::to_string(domain)};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return ChildProcess(argv, tempFile("fake_robot_" + std::to_string(domain) + ".log"));
}

// What a test sees on the domain, through kvp_dds.
struct Observer {
  explicit Observer(int domain)
      : participant(domain, "kvp-e2e-observer"),
        trajectory(participant),
        state(participant,
              [this](const dds::JointState& s) {
                std::lock_guard lock(mutex);
                last[s.robot] = s;
                ++count[s.robot];
                latency_ns.push_back(static_cast<std::int64_t>(dds::nowNs() - s.stamp_ns));
                changed.notify_all();
              }),
        status(participant, [this](const dds::CommandStatus& s) {
          std::lock_guard lock(mutex);
          statuses.push_back(s);
          receipt_ns.try_emplace(s.command_id, s.stamp_ns);  // the first: ACCEPTED
          changed.notify_all();
        }) {}

  bool waitFor(const std::function<bool()>& predicate, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, timeout, predicate);
  }
  std::optional<dds::CommandStatus> terminal(const std::string& id) {
    for (const dds::CommandStatus& s : statuses)
      if (s.command_id == id && (s.state == dds::CommandState::kSucceeded || s.state == dds::CommandState::kFailed ||
                                 s.state == dds::CommandState::kRejected))
        return s;
    return std::nullopt;
  }

  dds::Participant participant;
  dds::Writer<dds::JointTrajectory> trajectory;
  std::mutex mutex;
  std::condition_variable changed;
  std::map<std::string, dds::JointState> last;
  std::map<std::string, int> count;
  std::vector<std::int64_t> latency_ns;
  std::vector<dds::CommandStatus> statuses;
  std::map<std::string, std::uint64_t> receipt_ns;
  dds::Reader<dds::JointState> state;
  dds::Reader<dds::CommandStatus> status;
};

// A straight-line trajectory of `robot` from `from`, joint 0 by `delta` over `seconds`.
dds::JointTrajectory ramp(const dds::JointState& from, const std::string& id, double delta, double seconds) {
  dds::JointTrajectory t{from.robot, id, from.names, {}};
  const int n = 20;
  for (int i = 0; i <= n; ++i) {
    dds::TrajectoryPoint p;
    p.positions = from.positions;
    p.positions[0] += delta * i / n;
    p.time_from_start = seconds * i / n;
    t.points.push_back(p);
  }
  return t;
}

double median(std::vector<std::int64_t> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return static_cast<double>(v[v.size() / 2]);
}

TEST(DdsE2e, FakeRobotFollowsATrajectoryAndReportsStatus) {
  const int domain = 201;
  ChildProcess robot = fakeRobot(domain);
  Observer o(domain);
  ASSERT_TRUE(o.waitFor([&] { return o.last.count("arm_left") && o.last.count("arm_right"); }, 10s)) << robot.log();
  ASSERT_TRUE(o.trajectory.waitForMatch(1, 5s));
  dds::JointState start;
  {
    std::lock_guard lock(o.mutex);
    start = o.last["arm_left"];
  }
  ASSERT_EQ(start.names.size(), 6u);
  EXPECT_NEAR(start.positions[1], -1.5708, 1e-9);  // home

  // A first command completes discovery both ways (the reliable writer may
  // match before the driver's reader knows it); then receipt latencies.
  o.trajectory.write(ramp(start, "warm-up", 0.0, 0.05));
  ASSERT_TRUE(o.waitFor([&] { return o.terminal("warm-up").has_value(); }, 5s)) << robot.log();
  std::vector<std::int64_t> receipt;
  for (int i = 0; i < 5; ++i) {
    const std::string id = "zero" + std::to_string(i);
    const std::uint64_t sent = dds::nowNs();
    o.trajectory.write(ramp(start, id, 0.0, 0.01));
    ASSERT_TRUE(o.waitFor([&] { return o.terminal(id).has_value(); }, 5s)) << robot.log();
    std::lock_guard lock(o.mutex);
    receipt.push_back(static_cast<std::int64_t>(o.receipt_ns[id] - sent));
  }
  o.trajectory.write(ramp(start, "t1", 0.3, 0.4));
  ASSERT_TRUE(o.waitFor([&] { return o.terminal("t1").has_value(); }, 5s)) << robot.log();
  std::vector<dds::CommandState> states;
  {
    std::lock_guard lock(o.mutex);
    EXPECT_EQ(o.terminal("t1")->state, dds::CommandState::kSucceeded);
    for (const dds::CommandStatus& s : o.statuses)
      if (s.command_id == "t1") states.push_back(s.state);
  }
  ASSERT_GE(states.size(), 3u);
  EXPECT_EQ(states.front(), dds::CommandState::kAccepted);
  EXPECT_EQ(states[1], dds::CommandState::kExecuting);
  // The next state samples show the goal.
  ASSERT_TRUE(
      o.waitFor([&] { return std::abs(o.last["arm_left"].positions[0] - (start.positions[0] + 0.3)) < 1e-9; }, 1s));
  // About 100 Hz of state per robot.
  int before;
  {
    std::lock_guard lock(o.mutex);
    before = o.count["arm_right"];
  }
  std::this_thread::sleep_for(500ms);
  int after;
  {
    std::lock_guard lock(o.mutex);
    after = o.count["arm_right"];
  }
  EXPECT_GT(after - before, 25) << "state rate far below 100 Hz";
  std::lock_guard lock(o.mutex);
  std::cout << "[figure] trajectory command -> driver receipt (ACCEPTED stamp), median of 5: " << median(receipt) / 1e6
            << " ms\n"
            << "[figure] state sample published -> received, median of " << o.latency_ns.size() << ": "
            << median(o.latency_ns) / 1e6 << " ms\n"
            << "[figure] state rate per robot: " << (after - before) / 0.5 << " Hz\n";
}

TEST(DdsE2e, RejectFaultAndMalformedTrajectoriesAreRejectedWithTheReason) {
  const int domain = 202;
  ChildProcess robot = fakeRobot(domain, {"--reject", "1"});
  Observer o(domain);
  ASSERT_TRUE(o.waitFor([&] { return o.last.count("arm_left") > 0; }, 10s)) << robot.log();
  ASSERT_TRUE(o.trajectory.waitForMatch(1, 5s));
  dds::JointState start;
  {
    std::lock_guard lock(o.mutex);
    start = o.last["arm_left"];
  }
  o.trajectory.write(ramp(start, "r1", 0.1, 0.2));
  dds::JointTrajectory bad = ramp(start, "r2", 0.1, 0.2);
  bad.points[3].positions.pop_back();
  o.trajectory.write(bad);
  dds::JointTrajectory far = ramp(start, "r3", 0.1, 0.2);
  for (dds::TrajectoryPoint& p : far.points) p.positions[2] += 1.0;
  o.trajectory.write(far);
  ASSERT_TRUE(o.waitFor([&] { return o.terminal("r1") && o.terminal("r2") && o.terminal("r3"); }, 5s)) << robot.log();
  std::lock_guard lock(o.mutex);
  EXPECT_EQ(o.terminal("r1")->state, dds::CommandState::kRejected);
  EXPECT_NE(o.terminal("r1")->message.find("--reject 1"), std::string::npos) << o.terminal("r1")->message;
  EXPECT_EQ(o.terminal("r2")->state, dds::CommandState::kRejected);
  EXPECT_NE(o.terminal("r2")->message.find("points[3].positions: 5 values for 6 joints"), std::string::npos)
      << o.terminal("r2")->message;
  EXPECT_EQ(o.terminal("r3")->state, dds::CommandState::kRejected);
  EXPECT_NE(o.terminal("r3")->message.find("from the current state at joint elbow"), std::string::npos)
      << o.terminal("r3")->message;
}

TEST(DdsE2e, StopNowEndsTheMotionWhereItIs) {
  const int domain = 203;
  ChildProcess robot = fakeRobot(domain);
  Observer o(domain);
  ASSERT_TRUE(o.waitFor([&] { return o.last.count("arm_left") > 0; }, 10s)) << robot.log();
  ASSERT_TRUE(o.trajectory.waitForMatch(1, 5s));
  dds::JointState start;
  {
    std::lock_guard lock(o.mutex);
    start = o.last["arm_left"];
  }
  o.trajectory.write(ramp(start, "long", 1.0, 2.0));
  std::this_thread::sleep_for(300ms);
  o.trajectory.write({"arm_left", "stop1", {}, {}});
  ASSERT_TRUE(o.waitFor([&] { return o.terminal("long") && o.terminal("stop1"); }, 3s)) << robot.log();
  std::this_thread::sleep_for(100ms);
  std::lock_guard lock(o.mutex);
  EXPECT_EQ(o.terminal("long")->state, dds::CommandState::kFailed);
  EXPECT_NE(o.terminal("long")->message.find("stopped by stop1"), std::string::npos);
  EXPECT_EQ(o.terminal("stop1")->state, dds::CommandState::kSucceeded);
  const double moved = o.last["arm_left"].positions[0] - start.positions[0];
  EXPECT_GT(moved, 0.0);
  EXPECT_LT(moved, 0.5);
}

TEST(DdsE2e, DroppedRobotStopsPublishingAndTheOtherKeepsGoing) {
  const int domain = 204;
  ChildProcess robot = fakeRobot(domain, {"--drop-after", "0.1", "--fault-robot", "arm_left"});
  Observer o(domain);
  ASSERT_TRUE(o.waitFor([&] { return o.last.count("arm_left") > 0; }, 10s)) << robot.log();
  ASSERT_TRUE(o.trajectory.waitForMatch(1, 5s));
  dds::JointState start;
  {
    std::lock_guard lock(o.mutex);
    start = o.last["arm_left"];
  }
  o.trajectory.write(ramp(start, "d1", 0.5, 1.0));
  std::this_thread::sleep_for(400ms);
  int left, right;
  {
    std::lock_guard lock(o.mutex);
    left = o.count["arm_left"], right = o.count["arm_right"];
  }
  std::this_thread::sleep_for(300ms);
  std::lock_guard lock(o.mutex);
  EXPECT_EQ(o.count["arm_left"], left) << "arm_left still publishing";
  EXPECT_GT(o.count["arm_right"], right + 10);
  EXPECT_FALSE(o.terminal("d1").has_value());
}

// What Fast DDS keeps in /dev/shm (shared-memory transport segments, their
// locks and port semaphores, data-sharing pools).
std::set<std::string> shmEntries() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("fast", 0) == 0 || name.rfind("sem.fast", 0) == 0) out.insert(name);
  }
  return out;
}

TEST(DdsE2e, AKilledProcessLeavesNothingInDevShm) {
  // The default transport (UDPv4) leaves nothing; with Fast DDS's built-in
  // shared memory (KVP_DDS_TRANSPORT=shm) a SIGKILL leaves segments, which
  // shows that the check sees them (and they are removed here).
  const int domain = 102;
  Observer seen(domain);
  for (const bool shm : {false, true}) {
    SCOPED_TRACE(shm ? "shm" : "udp");
    const std::set<std::string> before = shmEntries();
    std::vector<std::string> argv{kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", std::to_string(domain)};
    if (shm) argv.insert(argv.begin(), {"/usr/bin/env", "KVP_DDS_TRANSPORT=shm"});
    int heard = 0;
    {
      std::lock_guard lock(seen.mutex);
      heard = seen.count["arm_left"];
    }
    ChildProcess robot(argv, tempFile(std::string("fake_robot_shm_") + (shm ? "on" : "off") + ".log"));
    ASSERT_TRUE(seen.waitFor([&] { return seen.count["arm_left"] > heard + 10; }, 15s)) << robot.log();
    robot.killNow();
    std::vector<std::string> left;
    for (const std::string& e : shmEntries())
      if (!before.count(e)) left.push_back(e);
    if (!shm) {
      EXPECT_TRUE(left.empty()) << left.size() << " new entries, e.g. " << left.front();
    } else {
      EXPECT_FALSE(left.empty());
      for (const std::string& e : left) std::filesystem::remove("/dev/shm/" + e);
    }
  }
}

TEST(DdsE2e, BadFlagsAndScenesExitWithTwo) {
  {
    ChildProcess p({kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", "400"}, tempFile("bad1.log"));
    EXPECT_EQ(p.wait(5s), 2);
    EXPECT_NE(p.log().find("--dds-domain"), std::string::npos) << p.log();
  }
  {
    ChildProcess p({kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", "1", "--fault-robot", "arm_middle"},
                   tempFile("bad2.log"));
    EXPECT_EQ(p.wait(10s), 2);
    EXPECT_NE(p.log().find("--fault-robot arm_middle: no such robot"), std::string::npos) << p.log();
  }
  {
    const std::string truth = tempFile("bad_truth.json");
    std::ofstream(truth) << R"({"isEmptyBottle": {"bottle0": "yes"}})";
    ChildProcess p({kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truth, "--dds-domain", "1"},
                   tempFile("bad3.log"));
    EXPECT_EQ(p.wait(10s), 2);
    EXPECT_NE(p.log().find("isEmptyBottle.bottle0: expected true or false, got \"yes\""), std::string::npos) << p.log();
  }
  {
    const std::string truth = tempFile("ok_truth.json");
    std::ofstream(truth) << R"({"isEmptyBottle": {"bottle0": true}})";
    ChildProcess p({kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truth, "--dds-domain", "1", "--add-object",
                    "bottle9:bottle:nowhere@1"},
                   tempFile("bad4.log"));
    EXPECT_EQ(p.wait(10s), 2);
    EXPECT_NE(p.log().find("no location 'nowhere'"), std::string::npos) << p.log();
  }
  // --move: each malformed value exits 2 with the reason.
  const std::string truth = tempFile("ok_truth.json");
  int n = 5;
  for (const auto& [value, reason] : std::vector<std::pair<std::string, std::string>>{
           {"bottle1", "expected NAME:LOCATION@SECONDS or NAME:X,Y,Z@SECONDS"},
           {"bottle1:left@soon", "time 'soon' is not a number"},
           {"bottle1:left@1.5s", "time '1.5s' is not a number"},
           {"bottle1:left@-1", "time -1 s is negative"},
           {"bottle7:left@1", "no object 'bottle7' in the scene or --add-object"},
           {"bottle1:nowhere@1", "no location 'nowhere'"},
           {"bottle1:0.1,0.2@1", "'0.1,0.2' is neither a location name nor X,Y,Z (3 numbers)"},
           {"bottle1:0.1,0.2,0.9,@1", "'0.1,0.2,0.9,' is neither a location name"},
           {"bottle1:0.1,up,0.9@1", "coordinate 'up' is not a number"},
           {"bottle1:0.1,0.2,inf@1", "coordinate 'inf' is not a number"}}) {
    ChildProcess p(
        {kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truth, "--dds-domain", "1", "--move", value},
        tempFile("bad" + std::to_string(n++) + ".log"));
    EXPECT_EQ(p.wait(10s), 2) << value;
    EXPECT_NE(p.log().find("--move '" + value + "': " + reason), std::string::npos) << value << ": " << p.log();
  }
}

// --- the Executor over DDS -------------------------------------------------------

class ExecutorOverDds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { scene_ = std::make_shared<const Scene>(Scene::fromFile(kScene)); }

  ActionMotion motion(const std::string& manipulator, double delta) const {
    return swingMotion(*scene_, manipulator, delta);
  }

  // senseIfEmpty(bottle0); true: the left arm picks it and the right arm puts it down; false: done.
  execution::ExecutablePlan plan() const {
    execution::ExecutablePlan p;
    const int done = p.plan.addDone();
    const int put = p.plan.addAction("putDown", {"robotright", "bottle0", "dishwasher"}, done);
    const int pick = p.plan.addAction("pickUp", {"robotleft", "bottle0", "l0"}, put);
    const int branch = p.plan.addBranch("isEmptyBottle(bottle0)", false, {{"false", done}, {"true", pick}});
    p.plan.root = p.plan.addAction("senseIfEmpty", {"bottle0", "l0"}, branch);
    p.motions[pick] = motion("robotleft", 0.3);
    p.motions[put] = motion("robotright", -0.3);
    return p;
  }

  ChildProcess vision(int domain, bool empty, const std::vector<std::string>& extra = {}) {
    const std::string truth = tempFile("truth_" + std::to_string(domain) + ".json");
    std::ofstream(truth) << R"({"isEmptyBottle": {"bottle0": )" << (empty ? "true" : "false") << "}}";
    std::vector<std::string> argv{kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truth, "--dds-domain",
                                  std::to_string(domain)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return ChildProcess(argv, tempFile("fake_vision_" + std::to_string(domain) + ".log"));
  }

  static std::shared_ptr<const Scene> scene_;
};
std::shared_ptr<const Scene> ExecutorOverDds::scene_;

execution::ExecutionOptions fastOptions() {
  execution::ExecutionOptions o;
  o.speed = 5.0;
  o.sense_timeout = 5.0;
  o.state_timeout = 5.0;  // first contact includes discovery; tightened below
  return o;
}

TEST_F(ExecutorOverDds, SensedValueFromVisionPicksTheBranch) {
  for (const bool empty : {true, false}) {
    const int domain = empty ? 205 : 206;
    ChildProcess robot = fakeRobot(domain);
    ChildProcess eyes = vision(domain, empty);
    server::DdsBridge ports(domain);
    ASSERT_TRUE(ports.waitForDrivers(1, 10s)) << robot.log();
    ASSERT_TRUE(ports.waitForVision(1, 10s)) << eyes.log();
    ASSERT_TRUE(ports.waitForVision(1, 10s)) << eyes.log();
    execution::Executor executor(scene_, ports, &ports, fastOptions());
    const execution::ExecutionResult r = executor.run(plan(), "e2e");
    ASSERT_EQ(r.state, execution::ExecutionState::kSucceeded) << r.reason << "\n" << robot.log() << eyes.log();
    EXPECT_EQ(r.sensed.at("isEmptyBottle(bottle0)"), empty ? "true" : "false");
    const std::string log = robot.log();
    EXPECT_EQ(log.find("trajectory arm_left") != std::string::npos, empty) << log;
    EXPECT_EQ(log.find("gripper arm_right") != std::string::npos, empty) << log;
    EXPECT_NE(eyes.log().find("sense e2e/sense/"), std::string::npos) << eyes.log();
    std::cout << "[figure] execution (" << (empty ? "empty" : "full") << " bottle, speed 5): " << r.duration << " s\n";
  }
}

TEST_F(ExecutorOverDds, RobotDroppingOutMidMotionFailsAndTheOtherArmIsStopped) {
  const int domain = 207;
  ChildProcess robot = fakeRobot(domain, {"--drop-after", "0.05", "--fault-robot", "arm_left"});
  ChildProcess eyes = vision(domain, true);
  server::DdsBridge ports(domain, 0.3);  // live as long as the executor waits
  ASSERT_TRUE(ports.waitForDrivers(1, 10s)) << robot.log();
  ASSERT_TRUE(ports.waitForVision(1, 10s)) << eyes.log();
  execution::ExecutionOptions o = fastOptions();
  o.speed = 1.0;
  execution::Executor executor(scene_, ports, &ports, o);
  // Tighten the state timeout once both robots are heard from.
  ASSERT_TRUE([&] {
    for (int i = 0; i < 500; ++i) {
      if (ports.state("arm_left") && ports.state("arm_right")) return true;
      std::this_thread::sleep_for(10ms);
    }
    return false;
  }());
  o.state_timeout = 0.3;
  execution::Executor tight(scene_, ports, &ports, o);
  const execution::ExecutionResult r = tight.run(plan(), "drop");
  ASSERT_EQ(r.state, execution::ExecutionState::kFailed) << robot.log();
  EXPECT_NE(r.reason.find("robot arm_left: no joint state for"), std::string::npos) << r.reason;
  ASSERT_TRUE(robot.waitForLog("stop arm_right drop/stop/", 2s)) << robot.log();
  // The world model says the same.
  std::map<std::string, bool> live;
  for (const server::RobotInfo& i : ports.robotInfo()) live[i.robot] = i.live;
  EXPECT_FALSE(live.at("arm_left"));
  EXPECT_TRUE(live.at("arm_right"));
}

TEST_F(ExecutorOverDds, RejectedTrajectoryFailsCleanly) {
  const int domain = 208;
  ChildProcess robot = fakeRobot(domain, {"--reject", "1"});
  ChildProcess eyes = vision(domain, true, {"--with-attributes"});
  server::DdsBridge ports(domain);
  ASSERT_TRUE(ports.waitForDrivers(1, 10s)) << robot.log();
  ASSERT_TRUE(ports.waitForVision(1, 10s)) << eyes.log();
  for (int i = 0; i < 1000 && !ports.attribute("bottle0", "isEmptyBottle"); ++i) std::this_thread::sleep_for(10ms);
  ASSERT_TRUE(ports.attribute("bottle0", "isEmptyBottle")) << eyes.log();
  execution::Executor executor(scene_, ports, &ports, fastOptions());
  const execution::ExecutionResult r = executor.run(plan(), "rej");
  ASSERT_EQ(r.state, execution::ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("REJECTED: fault injection: --reject 1"), std::string::npos) << r.reason;
  // The value came with the detections: no sense request was needed.
  EXPECT_EQ(eyes.log().find("sense "), std::string::npos) << eyes.log();
  EXPECT_TRUE(robot.waitForLog("stop arm_left rej/stop/", 2s)) << robot.log();
  EXPECT_TRUE(robot.waitForLog("stop arm_right rej/stop/", 2s)) << robot.log();
}

TEST_F(ExecutorOverDds, StalledRobotTimesOutAndEveryRobotIsStopped) {
  const int domain = 214;
  ChildProcess robot = fakeRobot(domain, {"--stall-after", "0.05"});
  ChildProcess eyes = vision(domain, true);
  server::DdsBridge ports(domain);
  ASSERT_TRUE(ports.waitForDrivers(1, 10s)) << robot.log();
  ASSERT_TRUE(ports.waitForVision(1, 10s)) << eyes.log();
  execution::ExecutionOptions o = fastOptions();
  o.timeout_margin = 0.2;
  execution::Executor executor(scene_, ports, &ports, o);
  const execution::ExecutionResult r = executor.run(plan(), "stall");
  ASSERT_EQ(r.state, execution::ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("no SUCCEEDED for stall/"), std::string::npos) << r.reason;
  EXPECT_TRUE(robot.waitForLog("stop arm_left stall/stop/", 2s)) << robot.log();
  EXPECT_TRUE(robot.waitForLog("stop arm_right stall/stop/", 2s)) << robot.log();
}

TEST_F(ExecutorOverDds, AddedObjectIsReportedToTheReplanner) {
  const int domain = 209;
  ChildProcess robot = fakeRobot(domain);
  ChildProcess eyes = vision(domain, true, {"--add-object", "bottle9:bottle:handoff@0.5"});
  server::DdsBridge ports(domain);
  ASSERT_TRUE(ports.waitForDrivers(1, 10s)) << robot.log();
  ASSERT_TRUE(ports.waitForVision(1, 10s)) << eyes.log();
  std::mutex first_mutex;
  std::vector<std::string> first_seen;
  ports.onDetection([&](const server::ObjectInfo& o, bool first) {
    std::lock_guard lock(first_mutex);
    if (first) first_seen.push_back(o.object);
  });
  execution::Executor executor(scene_, ports, &ports, fastOptions());
  std::vector<std::string> seen;
  executor.setReplanner([&](const execution::ReplanRequest& q) -> std::optional<execution::ExecutablePlan> {
    seen = q.new_objects;
    execution::ExecutablePlan p;
    p.plan.root = p.plan.addAction("pickUp", {"robotright", "bottle9", "handoff"}, p.plan.addDone());
    p.motions[p.plan.root] = motion("robotright", 0.2);
    return p;
  });
  const execution::ExecutionResult r = executor.run(plan(), "add");
  ASSERT_EQ(r.state, execution::ExecutionState::kSucceeded) << r.reason;
  EXPECT_EQ(seen, std::vector<std::string>{"bottle9"});
  EXPECT_EQ(r.replans, 1);
  {
    std::lock_guard lock(first_mutex);
    EXPECT_NE(std::find(first_seen.begin(), first_seen.end(), "bottle9"), first_seen.end());
  }
  for (const server::ObjectInfo& o : ports.objectInfo())
    if (o.object == "bottle9") {
      EXPECT_EQ(o.type, "bottle");
      EXPECT_EQ(o.sensor, "camera");
    }
}

}  // namespace
}  // namespace kvp::e2e
