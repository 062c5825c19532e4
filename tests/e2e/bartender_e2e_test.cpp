// The whole bartender over DDS, without HTTP: a geometric plan of the
// bartender scene (kvp::Session), executed by the Executor over the server's
// DdsBridge against kvp-fake-robot (--speed 50) and kvp-fake-vision with a
// truth file, one DDS domain per variant. Each truth variant takes its own
// branches and must end with exactly the empty bottles in the dishwasher and
// the full ones where they stood. Wall and CPU time are printed.

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "child_process.h"
#include "cli/scene_camera.h"
#include "execution/executor.h"
#include "knowledge/parser.h"
#include "kvp/session.h"
#include "ros2/scene_endpoints.h"
#include "server/dds_bridge.h"

namespace kvp::e2e {
namespace {

using namespace std::chrono_literals;

const std::string kScene = KVP_SOURCE_DIR "/models/bartender/scene.json";
const std::string kDomain = KVP_SOURCE_DIR "/models/bartender/domain.kvp";
const std::string kBin = KVP_BINARY_DIR "/bin/";
const std::string kOut = KVP_BINARY_DIR "/tests/e2e/";

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// kvp-fake-robot on the bartender scene, 50 times faster than real time.
std::vector<std::string> fakeRobot(int domain) {
  return {kBin + "kvp-fake-robot", "--scene", kScene, "--dds-domain", std::to_string(domain), "--speed", "50"};
}

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

class BartenderOverDds : public ::testing::TestWithParam<std::map<std::string, bool>> {
 protected:
  static void SetUpTestSuite() {
    scene_ = std::make_shared<const Scene>(Scene::fromFile(kScene));
    SessionOptions options;
    options.cache_folder = kOut + "volume_cache";
    std::filesystem::create_directories(options.cache_folder);
    session_ = Session::create(scene_, options);
    knowledge::Domain domain;
    knowledge::parseInto(domain, readFile(kDomain), kDomain);
    plan_ = std::make_shared<ScenePlanResult>(session_->plan(domain));
  }
  static std::shared_ptr<const Scene> scene_;
  static std::shared_ptr<const Session> session_;
  static std::shared_ptr<ScenePlanResult> plan_;
};
std::shared_ptr<const Scene> BartenderOverDds::scene_;
std::shared_ptr<const Session> BartenderOverDds::session_;
std::shared_ptr<ScenePlanResult> BartenderOverDds::plan_;

TEST_P(BartenderOverDds, EmptyBottlesEndInTheDishwasherFullOnesStay) {
  ASSERT_EQ(plan_->result.status, knowledge::PlanStatus::kSolved);
  const std::map<std::string, bool>& truth = GetParam();
  int domain = 211;
  std::string variant;
  for (const auto& [b, empty] : truth) variant += empty ? "E" : "F";
  domain += variant == "EEE" ? 0 : variant == "FFF" ? 1 : 2;

  std::ostringstream truth_json;
  truth_json << R"({"isEmptyBottle": {)";
  bool first = true;
  for (const auto& [b, empty] : truth)
    truth_json << (first ? "" : ", ") << '"' << b << "\": " << (empty ? "true" : "false"), first = false;
  truth_json << "}}";
  const std::string truth_file = kOut + "bartender_truth_" + variant + ".json";
  std::ofstream(truth_file) << truth_json.str();

  ChildProcess robot(fakeRobot(domain), kOut + "bartender_robot_" + variant + ".log");
  ChildProcess vision(
      {kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truth_file, "--dds-domain", std::to_string(domain)},
      kOut + "bartender_vision_" + variant + ".log");
  server::DdsBridge bridge(domain);
  ASSERT_TRUE(bridge.waitForDrivers(1, 10s)) << robot.log();
  ASSERT_TRUE(bridge.waitForVision(1, 10s)) << vision.log();

  execution::ExecutionOptions options;
  options.state_timeout = 5.0;  // includes the first state's discovery
  execution::Executor executor(scene_, bridge, &bridge, options);
  const double cpu0 = cpuSeconds();
  const execution::ExecutionResult r = executor.run(execution::ExecutablePlan::fromScenePlan(*plan_), "bt");
  const double cpu = cpuSeconds() - cpu0;
  ASSERT_EQ(r.state, execution::ExecutionState::kSucceeded) << r.reason << "\n" << robot.log();

  // Where each bottle ends: the last putDown of it in the trace, else where it stood.
  std::map<std::string, std::string> at;
  for (const SceneObject& o : scene_->objects())
    at[o.name] = scene_->locations()[static_cast<std::size_t>(o.location)].name;
  static const std::regex put(R"(^putDown\((\w+), (\w+), (\w+)\)$)");
  int actions = 0, handoffs = 0;
  for (const execution::TraceEntry& e : r.trace) {
    if (e.kind != "action") continue;
    ++actions;
    std::smatch m;
    if (std::regex_match(e.text, m, put)) {
      at[m[2]] = m[3];
      handoffs += m[3] == "handoff";
    }
  }
  for (const SceneObject& o : scene_->objects()) {
    bool empty;
    if (auto t = truth.find(o.name); t != truth.end())
      empty = t->second;
    else
      empty = o.attributes.at("isEmptyBottle");
    const std::string original = scene_->locations()[static_cast<std::size_t>(o.location)].name;
    EXPECT_EQ(at[o.name], empty ? "dishwasher" : original) << o.name << " (" << variant << ")";
    if (auto s = r.sensed.find("isEmptyBottle(" + o.name + ")"); s != r.sensed.end()) {
      EXPECT_EQ(s->second, empty ? "true" : "false");
    }
  }
  std::cout << "[figure] bartender " << variant << " (bottle0..2), fake robot --speed 50: " << actions << " actions, "
            << handoffs << " hand-offs, " << r.sensed.size() << " sensed, wall " << r.duration
            << " s, executor process CPU " << cpu << " s\n";
  std::vector<std::int64_t> latencies = bridge.stateLatencies();
  ASSERT_FALSE(latencies.empty());
  std::sort(latencies.begin(), latencies.end());
  std::cout << "[figure] state sample stamped by the driver -> DdsBridge world model updated: median "
            << static_cast<double>(latencies[latencies.size() / 2]) / 1e6 << " ms, p99 "
            << static_cast<double>(latencies[latencies.size() * 99 / 100]) / 1e6 << " ms over " << latencies.size()
            << " samples\n";
}

// Both arms at once, an arm per process (kvp-fake-robot --robot): the
// branch of the plan's schedule that overlaps most, executed; the two driver
// logs show the arms' trajectories overlapping in time, the bottles end as
// one action at a time has them, and a fault on one arm stops both.
class BartenderArmsAtOnce : public BartenderOverDds {
 protected:
  // The scheduled branch with the lowest makespan / sequential ratio.
  static const BranchSchedule& mostOverlapping() {
    const BranchSchedule* best = &plan_->schedule->branches.front();
    for (const BranchSchedule& b : plan_->schedule->branches)
      if (b.makespan / b.sequential < best->makespan / best->sequential) best = &b;
    return *best;
  }
  // That branch's outcomes as kvp-fake-vision's truth file.
  static std::string truthFile(const BranchSchedule& b, const std::string& name) {
    nlohmann::json truth = nlohmann::json::object();
    static const std::regex empty(R"(^isEmptyBottle\((\w+)\)$)");
    for (const auto& [fact, outcome] : b.outcomes) {
      std::smatch m;
      if (std::regex_match(fact, m, empty)) truth["isEmptyBottle"][m[1].str()] = outcome == "true";
    }
    const std::string file = kOut + "arms_at_once_truth_" + name + ".json";
    std::ofstream(file) << truth.dump();
    return file;
  }
  // One arm's kvp-fake-robot at real time: the executor commands `speed`
  // times faster, so the gripper takes 0.2 / speed s; states at 500 Hz, so
  // that the commands' latency stays small against the motions. `faults`
  // are its own flags.
  static std::vector<std::string> armProcess(int domain, const std::string& robot, int speed,
                                             const std::vector<std::string>& flags = {}) {
    std::vector<std::string> args = fakeRobot(domain);
    args.back() = "1";  // --speed
    args.insert(args.end(), {"--robot", robot, "--gripper-time", std::to_string(0.2 / speed), "--rate", "500"});
    args.insert(args.end(), flags.begin(), flags.end());
    return args;
  }
  // The bartender on `domain`: an arm per process, kvp-fake-vision with the
  // branch's outcomes, and the executor at `speed` times real time (logs
  // named after `name`); with `profile` kRos2 the arms are ROS 2 robots
  // (kvp-fake-robot --dds-profile ros2: FollowJointTrajectory and
  // GripperCommand on their scene ROS 2 names).
  struct Bar {
    Bar(int domain, const BranchSchedule& branch, const std::string& name, int speed,
        const std::vector<std::string>& left_faults = {}, server::DdsProfile profile = server::DdsProfile::kKvp)
        : left(armProcess(domain, "arm_left", speed, withProfile(left_faults, profile)),
               kOut + "arms_at_once_" + name + "_left.log"),
          right(armProcess(domain, "arm_right", speed, withProfile({}, profile)),
                kOut + "arms_at_once_" + name + "_right.log"),
          vision({kBin + "kvp-fake-vision", "--scene", kScene, "--truth", truthFile(branch, name), "--dds-domain",
                  std::to_string(domain)},
                 kOut + "arms_at_once_" + name + "_vision.log"),
          bridge(domain, 0.5, 60.0, profile),
          speed(speed) {
      bridge.setRos2Robots(ros2::sceneEndpoints(*scene_));
    }
    static std::vector<std::string> withProfile(std::vector<std::string> flags, server::DdsProfile profile) {
      if (profile == server::DdsProfile::kRos2) flags.insert(flags.end(), {"--dds-profile", "ros2"});
      return flags;
    }
    // The plan run to its end, or why the processes were not there.
    execution::ExecutionResult run(const std::string& id) {
      execution::ExecutionResult r;
      if (!bridge.waitForDrivers(2, 10s) || !bridge.waitForVision(1, 10s)) {
        r.reason = "no robots or no vision on DDS within 10 s:\n" + left.log() + right.log() + vision.log();
        return r;
      }
      execution::ExecutionOptions options;
      options.state_timeout = 5.0;
      options.speed = speed;
      execution::Executor executor(scene_, bridge, &bridge, options);
      return executor.run(execution::ExecutablePlan::fromScenePlan(*plan_), id);
    }
    ChildProcess left, right, vision;
    server::DdsBridge bridge;
    int speed;
  };
  // Each bottle ends where the sensed values (or the scene) say: the empty
  // ones in the dishwasher, the others where they stood (the last ended
  // putDown of each, else its place).
  static void expectBottlesWhereTheyBelong(const execution::ExecutionResult& r) {
    std::map<std::string, std::string> at;
    for (const SceneObject& o : scene_->objects())
      at[o.name] = scene_->locations()[static_cast<std::size_t>(o.location)].name;
    static const std::regex put(R"(^putDown\((\w+), (\w+), (\w+)\)$)");
    for (const execution::TraceEntry& e : r.trace) {
      std::smatch m;
      if (e.kind == "ended" && std::regex_match(e.text, m, put)) at[m[2]] = m[3];
    }
    for (const SceneObject& o : scene_->objects()) {
      auto s = r.sensed.find("isEmptyBottle(" + o.name + ")");
      const bool empty = s != r.sensed.end() ? s->second == "true" : o.attributes.at("isEmptyBottle");
      EXPECT_EQ(at[o.name], empty ? "dishwasher" : scene_->locations()[static_cast<std::size_t>(o.location)].name)
          << o.name;
    }
  }
  // A trajectory in a driver log: from "trajectory ROBOT ID ... at T" to
  // "succeeded ROBOT ID at T" (or to its robot's next stop).
  struct Played {
    std::string id;
    double begin = 0, end = 0;
  };
  static std::vector<Played> played(const std::string& log, const std::string& robot) {
    static const std::regex line(R"(^(trajectory|succeeded|stop) (\w+) (\S+).* at ([0-9.]+)$)");
    std::vector<Played> out;
    std::map<std::string, std::size_t> open;
    std::istringstream in(log);
    for (std::string text; std::getline(in, text);) {
      std::smatch m;
      if (!std::regex_match(text, m, line) || m[2] != robot) continue;
      const double t = std::stod(m[4]);
      if (m[1] == "trajectory") {
        open[m[3]] = out.size();
        out.push_back({m[3], t, -1});
      } else if (m[1] == "succeeded") {
        if (auto it = open.find(m[3]); it != open.end()) out[it->second].end = t, open.erase(it);
      } else {
        for (const auto& [id, k] : open) out[k].end = t;
        open.clear();
      }
    }
    return out;
  }
};

TEST_F(BartenderArmsAtOnce, TwoRobotsOverlapAndEndAsOneAtATime) {
  ASSERT_EQ(plan_->result.status, knowledge::PlanStatus::kSolved);
  ASSERT_TRUE(plan_->schedule);
  const BranchSchedule& branch = mostOverlapping();
  ASSERT_LT(branch.makespan, branch.sequential) << "no branch of the bartender's schedule overlaps";
  // Ten times real time, all of it on the executor's clock, so that the
  // timed overlaps keep their planned offsets.
  Bar bar(107, branch, "overlap", 10);
  const execution::ExecutionResult r = bar.run("ao");
  ChildProcess &left = bar.left, &right = bar.right;
  ASSERT_EQ(r.state, execution::ExecutionState::kSucceeded) << r.reason << "\n" << left.log() << right.log();

  // The driver logs: some trajectory of each arm runs while one of the other's does.
  const std::vector<Played> l = played(left.log(), "arm_left"), rr = played(right.log(), "arm_right");
  ASSERT_FALSE(l.empty()) << left.log();
  ASSERT_FALSE(rr.empty()) << right.log();
  double together = 0;
  for (const Played& a : l)
    for (const Played& b : rr)
      if (a.end > 0 && b.end > 0) together += std::max(0.0, std::min(a.end, b.end) - std::max(a.begin, b.begin));
  EXPECT_GT(together, 0.0) << "no two trajectories of the arms overlap in time\n" << left.log() << right.log();

  // Every action on the branch ran, and ended: as one at a time would.
  std::vector<int> ran;
  for (const execution::TraceEntry& e : r.trace)
    if (e.kind == "ended") ran.push_back(e.node);
  std::vector<int> planned;
  for (const ScheduledAction& a : branch.actions) planned.push_back(a.node);
  std::sort(ran.begin(), ran.end());
  std::sort(planned.begin(), planned.end());
  EXPECT_EQ(ran, planned);
  expectBottlesWhereTheyBelong(r);
  EXPECT_LT(r.makespan, r.sequential_duration);
  std::cout << "[figure] arms at once, bartender branch";
  for (const auto& [fact, outcome] : branch.outcomes) std::cout << " " << fact << "=" << outcome;
  std::cout << ": planned makespan " << branch.makespan << " s of " << branch.sequential
            << " s one at a time; executed at speed 10 makespan " << r.makespan << " s of " << r.sequential_duration
            << " s (" << r.makespan / r.sequential_duration << "), trajectories together " << together << " s\n";
}

// The same two arms as ROS 2 robots: kvp-server's ros2 profile sends each
// motion as a FollowJointTrajectory goal and each gripper command as a
// GripperCommand goal to kvp-fake-robot --dds-profile ros2 (rmw_fastrtps's
// request/reply pairing), reads the arms' sensor_msgs JointState, and the
// bartender ends as over KVP's topics.
TEST_F(BartenderArmsAtOnce, TwoRos2RobotsRunTheBartender) {
  ASSERT_EQ(plan_->result.status, knowledge::PlanStatus::kSolved);
  ASSERT_TRUE(plan_->schedule);
  const BranchSchedule& branch = mostOverlapping();
  Bar bar(118, branch, "ros2", 10, {}, server::DdsProfile::kRos2);
  const execution::ExecutionResult r = bar.run("r2");
  ASSERT_EQ(r.state, execution::ExecutionState::kSucceeded) << r.reason << "\n" << bar.left.log() << bar.right.log();
  // Every motion went as a goal: its command id on the robot is the goal id (32 hex digits).
  static const std::regex goal(R"(^trajectory arm_(left|right) [0-9a-f]{32} \d+ points)");
  int goals = 0;
  for (const std::string& log : {bar.left.log(), bar.right.log()}) {
    std::istringstream in(log);
    for (std::string line; std::getline(in, line);) goals += std::regex_search(line, goal);
  }
  int moves = 0, grips = 0;
  for (const execution::TraceEntry& e : r.trace) {
    moves += e.kind == "move";
    grips += e.kind == "gripper";
  }
  EXPECT_GT(goals, 0) << bar.left.log();
  EXPECT_EQ(goals, moves) << bar.left.log() << bar.right.log();
  // And every gripper command a GripperCommand goal: "gripper ROBOT GOAL_ID close|open".
  static const std::regex grip(R"(^gripper arm_(left|right) [0-9a-f]{32} (close|open) at )");
  int grip_goals = 0;
  for (const std::string& log : {bar.left.log(), bar.right.log()}) {
    std::istringstream in(log);
    for (std::string line; std::getline(in, line);) grip_goals += std::regex_search(line, grip);
  }
  EXPECT_GT(grips, 0);
  EXPECT_EQ(grip_goals, grips) << bar.left.log() << bar.right.log();
  expectBottlesWhereTheyBelong(r);
  std::vector<std::int64_t> latencies = bar.bridge.stateLatencies();
  ASSERT_FALSE(latencies.empty());
  std::sort(latencies.begin(), latencies.end());
  std::cout << "[figure] bartender on two ROS 2 robots (ros2 profile), speed 10: " << goals
            << " FollowJointTrajectory goals, " << grip_goals << " GripperCommand goals, makespan " << r.makespan
            << " s of " << r.sequential_duration << " s; JointState stamped -> world model: median "
            << static_cast<double>(latencies[latencies.size() / 2]) / 1e6 << " ms, p99 "
            << static_cast<double>(latencies[latencies.size() * 99 / 100]) / 1e6 << " ms\n";
}

TEST_F(BartenderArmsAtOnce, AFaultOnOneArmStopsBoth) {
  ASSERT_TRUE(plan_->schedule);
  const BranchSchedule& branch = mostOverlapping();
  // The left arm's action that begins deepest inside an action of the right
  // arm, by the schedule: the left process rejects its first trajectory,
  // while the right arm is in the middle of that action.
  const ScheduledAction* chosen = nullptr;
  const ScheduledAction* during = nullptr;
  double margin = 0;
  for (const ScheduledAction& a : branch.actions) {
    if (a.arm != "robotleft") continue;
    for (const ScheduledAction& b : branch.actions) {
      const double m = std::min(a.start - b.start, b.end - a.start);
      if (b.arm == "robotright" && m > margin) margin = m, chosen = &a, during = &b;
    }
  }
  ASSERT_TRUE(chosen && margin >= 1.0) << "no left action starts well inside a right one";
  int reject = 0;  // the left process's trajectories up to it, moves that go somewhere only
  for (const ScheduledAction& a : branch.actions) {
    if (a.arm != "robotleft" || a.start > chosen->start) continue;
    const ActionMotion& m = plan_->motions.at(static_cast<std::size_t>(plan_->node_motion.at(a.node)));
    for (const MotionSegment& seg : m.segments) {
      if (seg.kind != MotionSegment::Kind::kMove || seg.path.size() < 2) continue;
      if ((seg.path.front() - seg.path.back()).cwiseAbs().maxCoeff() < 1e-9) continue;
      ++reject;
      if (&a == chosen) break;
    }
  }
  // Five times real time on the executor's clock.
  Bar bar(108, branch, "fault", 5, {"--reject", std::to_string(reject)});
  const execution::ExecutionResult r = bar.run("af");
  ChildProcess &left = bar.left, &right = bar.right;
  ASSERT_EQ(r.state, execution::ExecutionState::kFailed) << r.reason << "\n" << left.log() << right.log();
  EXPECT_NE(r.reason.find("REJECTED"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find(chosen->call), std::string::npos) << r.reason;
  EXPECT_TRUE(left.waitForLog("stop arm_left af/stop/", 5s)) << left.log();
  EXPECT_TRUE(right.waitForLog("stop arm_right af/stop/", 5s)) << right.log();
  // The right arm was stopped in the middle of its action: begun, never ended.
  bool begun = false, ended = false;
  for (const execution::TraceEntry& e : r.trace) {
    begun |= e.kind == "action" && e.node == during->node;
    ended |= e.kind == "ended" && e.node == during->node;
  }
  EXPECT_TRUE(begun && !ended) << during->call << " begun " << begun << ", ended " << ended;
  // Nothing is commanded after the stop.
  for (const auto& [log, robot] : {std::pair{left.log(), "arm_left"}, std::pair{right.log(), "arm_right"}}) {
    const std::size_t stop = log.find(std::string("stop ") + robot);
    ASSERT_NE(stop, std::string::npos);
    EXPECT_EQ(log.find(std::string("trajectory ") + robot, stop), std::string::npos) << log;
  }
}

// The same with perception: kvp-vision reads frames rendered from the scene's
// camera (bottle0 and bottle2 empty) and answers the sense requests from what
// it sees in them; no truth file anywhere.
class BartenderWithVision : public BartenderOverDds {
 protected:
  // Renders the frames into their own folder; `hidden` objects are not drawn.
  static std::string renderFrames(const std::string& name, const std::set<std::string>& hidden) {
    const std::string dir = kOut + "vision_frames_" + name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    cli::SceneRenderOptions o;
    o.empty = {{"bottle0", true}, {"bottle1", false}, {"bottle2", true}};
    o.hidden = hidden;
    o.clutter = 2;
    const cli::RenderedScene r = cli::renderScene(*session_, "camera", o);
    vision::writeFrame(r.frame, dir + "/frame0001_rgb.png", dir + "/frame0001_depth.png");
    std::ofstream(dir + "/camera.json") << r.camera.toJson();
    return dir;
  }

  // The bartender's plan executed on DDS domain `domain` with kvp-fake-robot
  // and kvp-vision on `frames`; the node's log in `vision_log`.
  static execution::ExecutionResult execute(int domain, const std::string& frames, const std::string& name,
                                            std::string& vision_log) {
    ChildProcess robot(fakeRobot(domain), kOut + "vision_" + name + "_robot.log");
    ChildProcess vision(
        {kBin + "kvp-vision", "--scene", kScene, "--frames", frames, "--dds-domain", std::to_string(domain)},
        kOut + "vision_" + name + "_node.log");
    server::DdsBridge bridge(domain);
    execution::ExecutionResult r;
    if (!bridge.waitForDrivers(1, 10s) || !bridge.waitForVision(1, 10s)) {
      r.reason = "no robot or no vision on DDS within 10 s:\n" + robot.log() + vision.log();
      vision_log = vision.log();
      return r;
    }
    execution::ExecutionOptions options;
    options.state_timeout = 5.0;
    execution::Executor executor(scene_, bridge, &bridge, options);
    r = executor.run(execution::ExecutablePlan::fromScenePlan(*plan_), name);
    vision_log = vision.log();
    return r;
  }
};

TEST_F(BartenderWithVision, WhatTheCameraSeesPicksTheBranches) {
  ASSERT_EQ(plan_->result.status, knowledge::PlanStatus::kSolved);
  std::string log;
  const execution::ExecutionResult r = execute(103, renderFrames("seen", {}), "seen", log);
  ASSERT_EQ(r.state, execution::ExecutionState::kSucceeded) << r.reason << "\n" << log;
  std::map<std::string, std::string> at;
  static const std::regex put(R"(^putDown\((\w+), (\w+), (\w+)\)$)");
  for (const execution::TraceEntry& e : r.trace) {
    std::smatch m;
    if (e.kind == "action" && std::regex_match(e.text, m, put)) at[m[2]] = m[3];
    if (e.kind == "sensed") {
      EXPECT_NE(e.source.find("sense request"), std::string::npos) << e.text << ": " << e.source;
    }
  }
  EXPECT_EQ(at["bottle0"], "dishwasher");
  EXPECT_EQ(at["bottle2"], "dishwasher");
  EXPECT_EQ(at.count("bottle1"), 0u) << "the full bottle1 was moved";
  EXPECT_EQ(r.sensed.at("isEmptyBottle(bottle1)"), "false");
  EXPECT_NE(log.find("isEmptyBottle(bottle0) -> true"), std::string::npos) << log;
}

// A bottle the camera cannot see (not in the frames) is not guessed: its
// sense request is answered "unknown" and the execution fails, saying so.
TEST_F(BartenderWithVision, ABottleTheCameraCannotSeeIsASensingFailure) {
  ASSERT_EQ(plan_->result.status, knowledge::PlanStatus::kSolved);
  std::string log;
  const execution::ExecutionResult r = execute(104, renderFrames("hidden", {"bottle1"}), "hidden", log);
  EXPECT_EQ(r.state, execution::ExecutionState::kFailed);
  EXPECT_NE(r.reason.find("isEmptyBottle(bottle1)"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("unknown"), std::string::npos) << r.reason;
  EXPECT_NE(log.find("isEmptyBottle(bottle1) -> unknown (not in the latest frame)"), std::string::npos) << log;
}

// A bottle the scene does not know (drawn at the hand-off place) is
// published under a name of its own, with the others under theirs; a frame
// that cannot be read is skipped and the node goes on with the next.
TEST_F(BartenderWithVision, ANewBottleGetsANameAndABadFrameIsSkipped) {
  const int domain = 105;
  const std::string dir = kOut + "vision_frames_new";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  cli::SceneRenderOptions o;
  cli::RenderedScene r = cli::renderScene(*session_, "camera", o);
  // bottle3's body again, moved from `right` to `handoff`.
  const geometry::Pose right = scene_->locations()[static_cast<std::size_t>(scene_->findLocation("right"))].pose;
  const geometry::Pose handoff = scene_->locations()[static_cast<std::size_t>(scene_->findLocation("handoff"))].pose;
  vision::RenderBody extra;
  for (const vision::RenderBody& b : r.bodies)
    if (b.liquid_top && (b.volume.aabb().min.head<2>() - right.translation().head<2>()).norm() < 0.1) extra = b;
  ASSERT_FALSE(extra.volume.bodies.empty());
  extra.volume = extra.volume.transformed(handoff * right.inverse());
  r.bodies.push_back(extra);
  vision::writeFrame(vision::render(r.camera, r.bodies), dir + "/a_rgb.png", dir + "/a_depth.png");
  std::ofstream(dir + "/camera.json") << r.camera.toJson();

  server::DdsBridge bridge(domain);
  ChildProcess vision(
      {kBin + "kvp-vision", "--scene", kScene, "--frames", dir, "--dds-domain", std::to_string(domain), "--rate", "10"},
      kOut + "vision_new_node.log");
  auto seen = [&](const std::string& name) {
    for (int i = 0; i < 300; ++i) {  // up to 30 s on a loaded machine; it ends when seen
      for (const server::ObjectInfo& info : bridge.objectInfo())
        if (info.object == name) return info;
      std::this_thread::sleep_for(100ms);
    }
    return server::ObjectInfo{};
  };
  const server::ObjectInfo fresh = seen("bottle_v1");
  ASSERT_EQ(fresh.object, "bottle_v1") << vision.log();
  EXPECT_EQ(fresh.type, "bottle");
  EXPECT_NEAR(fresh.pose.x, handoff.translation().x(), 0.03);
  EXPECT_NEAR(fresh.pose.y, handoff.translation().y(), 0.03);
  EXPECT_EQ(seen("bottle3").object, "bottle3");

  // A newer pair that is not an image: skipped, said, and the node lives on.
  // Newer by its file times, set a second past the good pair's.
  std::ofstream(dir + "/b_rgb.png") << "not a png";
  std::ofstream(dir + "/b_depth.png") << "not a png";
  const auto newer = std::filesystem::last_write_time(dir + "/a_rgb.png") + std::chrono::seconds(1);
  std::filesystem::last_write_time(dir + "/b_rgb.png", newer);
  std::filesystem::last_write_time(dir + "/b_depth.png", newer);
  for (int i = 0; i < 300 && vision.log().find("skipped") == std::string::npos; ++i) std::this_thread::sleep_for(100ms);
  EXPECT_NE(vision.log().find("frame " + dir + "/b_rgb.png skipped"), std::string::npos) << vision.log();
  EXPECT_TRUE(vision.running()) << vision.log();
}

INSTANTIATE_TEST_SUITE_P(
    TruthVariants, BartenderOverDds,
    ::testing::Values(std::map<std::string, bool>{{"bottle0", true}, {"bottle1", true}, {"bottle2", true}},
                      std::map<std::string, bool>{{"bottle0", false}, {"bottle1", false}, {"bottle2", false}},
                      std::map<std::string, bool>{{"bottle0", true}, {"bottle1", false}, {"bottle2", true}}));

}  // namespace
}  // namespace kvp::e2e
