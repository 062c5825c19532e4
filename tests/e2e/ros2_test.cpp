// The ros2 DDS profile over DDS loopback, in one process: kvp-server's
// DdsBridge (DdsProfile::kRos2) against kvp_ros2's ControllerServer, the
// robot's side of ROS 2's joint_state_broadcaster, joint_trajectory_controller
// and gripper action controller, with rmw_fastrtps's request/reply pairing.
// Each test has its own DDS domain id (109, 110, 112..116, 124).
//
// What is exchanged: JointState on rt/<ns>/joint_states into the world
// model; a trajectory as a FollowJointTrajectory goal (send_goal request and
// reply, status, feedback, get_result) with its answers as command statuses:
// accepted and succeeded, rejected, aborted with the error string, canceled
// by a stop; a gripper command as a GripperCommand goal.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"
#include "ros2/ros2.h"
#include "server/dds_bridge.h"

namespace kvp::e2e {
namespace {

using namespace std::chrono_literals;

ros2::RobotEndpoints endpoints(const std::string& robot) {
  ros2::RobotEndpoints e;
  e.robot = robot;
  e.joint_states = "/" + robot + "/joint_states";
  e.trajectory_controller = "/" + robot + "/joint_trajectory_controller";
  e.gripper_action = "/" + robot + "/gripper_controller/gripper_cmd";
  return e;
}

// A robot on ROS 2's side: publishes its joint state at 100 Hz and hands
// every goal to the test, which answers through `controller`.
class Robot {
 public:
  Robot(int domain, const std::string& name) : participant_(domain, "ros2-robot"), name_(name) {
    ros2::ControllerServer::Callbacks callbacks;
    callbacks.on_trajectory = [this](const dds::JointTrajectory& t) {
      std::lock_guard lock(mutex_);
      trajectories_.push_back(t);
      cv_.notify_all();
    };
    callbacks.on_gripper = [this](const dds::GripperCommand& g) {
      std::lock_guard lock(mutex_);
      grippers_.push_back(g);
      cv_.notify_all();
    };
    controller = std::make_unique<ros2::ControllerServer>(participant_, endpoints(name), callbacks);
    publisher_ = std::thread([this] {
      while (!stop_.load()) {
        controller->publishState({name_, {"j1", "j2"}, {0.1, 0.2}, {0.0, 0.0}, 0});
        std::this_thread::sleep_for(10ms);
      }
    });
  }
  ~Robot() {
    stop_.store(true);
    publisher_.join();
  }

  // The `n`-th trajectory (0-based) received, waiting up to 5 s.
  std::optional<dds::JointTrajectory> trajectory(std::size_t n) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, 5s, [&] { return trajectories_.size() > n; })) return std::nullopt;
    return trajectories_[n];
  }
  std::optional<dds::GripperCommand> gripper(std::size_t n) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, 5s, [&] { return grippers_.size() > n; })) return std::nullopt;
    return grippers_[n];
  }

 private:
  dds::Participant participant_;  // outlives the controller's endpoints

 public:
  std::unique_ptr<ros2::ControllerServer> controller;

 private:
  std::string name_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<dds::JointTrajectory> trajectories_;
  std::vector<dds::GripperCommand> grippers_;
  std::atomic<bool> stop_{false};
  std::thread publisher_;
};

execution::TrajectoryCommand move(const std::string& robot, const std::string& id) {
  execution::TrajectoryCommand c{robot, id, {"j1", "j2"}, {}};
  for (int i = 0; i <= 2; ++i) {
    motion::TrajectorySample p;
    p.time = 0.5 * i;
    p.position = Eigen::Vector2d(0.1 + 0.1 * i, 0.2);
    p.velocity = Eigen::Vector2d::Zero();
    p.acceleration = Eigen::Vector2d::Zero();
    c.points.push_back(p);
  }
  return c;
}

// The bridge's status of `id` once `done` holds for it (or the last seen after 5 s).
template <class Done>
std::optional<execution::CommandStatus> statusWhen(const server::DdsBridge& bridge, const std::string& robot,
                                                   const std::string& id, Done done) {
  std::optional<execution::CommandStatus> s;
  for (int i = 0; i < 500; ++i) {
    s = bridge.status(robot, id);
    if (s && done(*s)) return s;
    std::this_thread::sleep_for(10ms);
  }
  return s;
}
bool isState(const std::optional<execution::CommandStatus>& s, execution::CommandState state) {
  return s && s->state == state;
}

struct Bridge {
  explicit Bridge(int domain) : bridge(domain, 0.5, 60.0, server::DdsProfile::kRos2) {
    bridge.setRos2Robots({endpoints("arm")});
  }
  server::DdsBridge bridge;
};

TEST(Ros2Profile, JointStatesReachTheWorldModelAndAGoalSucceeds) {
  Robot robot(109, "arm");
  Bridge b(109);
  ASSERT_TRUE(b.bridge.waitForDrivers(1, 10s));
  ASSERT_TRUE(robot.controller->waitForClient(10s));
  // The state, by the robot's names.
  std::optional<execution::RobotState> state;
  for (int i = 0; i < 500 && !state; ++i, std::this_thread::sleep_for(10ms)) state = b.bridge.state("arm");
  ASSERT_TRUE(state);
  EXPECT_EQ(state->names, (std::vector<std::string>{"j1", "j2"}));
  EXPECT_DOUBLE_EQ(state->positions[1], 0.2);

  b.bridge.sendTrajectory(move("arm", "c1"));
  std::optional<dds::JointTrajectory> goal = robot.trajectory(0);
  ASSERT_TRUE(goal);
  EXPECT_EQ(goal->robot, "arm");
  EXPECT_EQ(goal->command_id.size(), 32u) << goal->command_id;  // the goal id in hex
  EXPECT_EQ(goal->names, (std::vector<std::string>{"j1", "j2"}));
  ASSERT_EQ(goal->points.size(), 3u);
  EXPECT_DOUBLE_EQ(goal->points.back().positions[0], 0.3);
  EXPECT_NEAR(goal->points.back().time_from_start, 1.0, 1e-9);

  robot.controller->reportStatus(goal->command_id, dds::CommandState::kAccepted);
  EXPECT_TRUE(isState(
      statusWhen(b.bridge, "arm", "c1", [](auto& st) { return st.state == execution::CommandState::kAccepted; }),
      execution::CommandState::kAccepted));
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kExecuting, 0.5);
  std::optional<execution::CommandStatus> s =
      statusWhen(b.bridge, "arm", "c1", [](auto& st) { return st.state == execution::CommandState::kExecuting; });
  ASSERT_TRUE(isState(s, execution::CommandState::kExecuting));
  EXPECT_NEAR(s->progress, 0.5, 1e-6);  // from the feedback's desired time
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kSucceeded, 1.0);
  EXPECT_TRUE(isState(
      statusWhen(b.bridge, "arm", "c1", [](auto& st) { return st.state == execution::CommandState::kSucceeded; }),
      execution::CommandState::kSucceeded));
}

TEST(Ros2Profile, ARejectedGoalIsRejected) {
  Robot robot(110, "arm");
  Bridge b(110);
  ASSERT_TRUE(b.bridge.waitForDrivers(1, 10s));
  b.bridge.sendTrajectory(move("arm", "c2"));
  std::optional<dds::JointTrajectory> goal = robot.trajectory(0);
  ASSERT_TRUE(goal);
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kRejected, 0.0, "starts too far");
  std::optional<execution::CommandStatus> s =
      statusWhen(b.bridge, "arm", "c2", [](auto& st) { return st.state == execution::CommandState::kRejected; });
  ASSERT_TRUE(isState(s, execution::CommandState::kRejected));
  EXPECT_NE(s->message.find("goal rejected by /arm/joint_trajectory_controller/follow_joint_trajectory"),
            std::string::npos)
      << s->message;
}

TEST(Ros2Profile, AnAbortedGoalFailsWithTheControllersErrorString) {
  Robot robot(112, "arm");
  Bridge b(112);
  ASSERT_TRUE(b.bridge.waitForDrivers(1, 10s));
  b.bridge.sendTrajectory(move("arm", "c3"));
  std::optional<dds::JointTrajectory> goal = robot.trajectory(0);
  ASSERT_TRUE(goal);
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kExecuting, 0.1);
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kFailed, 0.1, "joint j1 stalled");
  std::optional<execution::CommandStatus> s =
      statusWhen(b.bridge, "arm", "c3", [](auto& st) { return st.state == execution::CommandState::kFailed; });
  ASSERT_TRUE(isState(s, execution::CommandState::kFailed));
  EXPECT_EQ(s->message, "aborted: error_code -4: joint j1 stalled");
}

TEST(Ros2Profile, AStopCancelsTheGoal) {
  Robot robot(113, "arm");
  Bridge b(113);
  ASSERT_TRUE(b.bridge.waitForDrivers(1, 10s));
  b.bridge.sendTrajectory(move("arm", "c4"));
  std::optional<dds::JointTrajectory> goal = robot.trajectory(0);
  ASSERT_TRUE(goal);
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kExecuting, 0.2);
  ASSERT_TRUE(isState(
      statusWhen(b.bridge, "arm", "c4", [](auto& st) { return st.state == execution::CommandState::kExecuting; }),
      execution::CommandState::kExecuting));
  b.bridge.sendTrajectory({"arm", "stop1", {}, {}});
  // The cancel reaches the robot as a stop (zero points) ...
  std::optional<dds::JointTrajectory> stop = robot.trajectory(1);
  ASSERT_TRUE(stop);
  EXPECT_TRUE(stop->points.empty());
  EXPECT_EQ(stop->command_id.rfind("cancel/", 0), 0u) << stop->command_id;
  EXPECT_TRUE(isState(
      statusWhen(b.bridge, "arm", "stop1", [](auto& st) { return st.state == execution::CommandState::kSucceeded; }),
      execution::CommandState::kSucceeded));
  // ... and the goal the robot then ends is reported canceled.
  robot.controller->reportStatus(goal->command_id, dds::CommandState::kFailed, 0.2, "stopped");
  std::optional<execution::CommandStatus> s =
      statusWhen(b.bridge, "arm", "c4", [](auto& st) { return st.state == execution::CommandState::kFailed; });
  ASSERT_TRUE(isState(s, execution::CommandState::kFailed));
  EXPECT_EQ(s->message.rfind("canceled", 0), 0u) << s->message;
}

TEST(Ros2Profile, AGripperCommandIsAGripperCommandGoal) {
  Robot robot(114, "arm");
  Bridge b(114);
  ASSERT_TRUE(b.bridge.waitForDrivers(1, 10s));
  b.bridge.sendGripper({"arm", "g1", true});
  std::optional<dds::GripperCommand> g = robot.gripper(0);
  ASSERT_TRUE(g);
  EXPECT_TRUE(g->close);  // position 0 (closed), not 0.04 (open)
  robot.controller->reportStatus(g->command_id, dds::CommandState::kAccepted);
  robot.controller->reportStatus(g->command_id, dds::CommandState::kSucceeded, 1.0);
  EXPECT_TRUE(isState(
      statusWhen(b.bridge, "arm", "g1", [](auto& st) { return st.state == execution::CommandState::kSucceeded; }),
      execution::CommandState::kSucceeded));
  b.bridge.sendGripper({"arm", "g2", false});
  g = robot.gripper(1);
  ASSERT_TRUE(g);
  EXPECT_FALSE(g->close);
}

TEST(Ros2Profile, AMalformedGoalIsRejectedBeforeTheRobot) {
  Robot robot(124, "arm");
  Bridge b(124);
  ASSERT_TRUE(b.bridge.waitForDrivers(1, 10s));
  execution::TrajectoryCommand bad = move("arm", "c6");
  bad.points[1].position = Eigen::VectorXd::Constant(1, 0.2);  // one value for two joints
  b.bridge.sendTrajectory(bad);
  EXPECT_TRUE(isState(
      statusWhen(b.bridge, "arm", "c6", [](auto& st) { return st.state == execution::CommandState::kRejected; }),
      execution::CommandState::kRejected));
  // The robot never saw it; a good one after it goes through.
  b.bridge.sendTrajectory(move("arm", "c7"));
  std::optional<dds::JointTrajectory> goal = robot.trajectory(0);
  ASSERT_TRUE(goal);
  EXPECT_EQ(goal->points.size(), 3u);
  EXPECT_EQ(goal->points[1].positions.size(), 2u);
}

TEST(Ros2Profile, CommandsForRobotsThatAreNotThereAreRejected) {
  Bridge b(115);
  // No robot on the domain: nothing serves the action or the topic.
  b.bridge.sendTrajectory(move("arm", "c5"));
  std::optional<execution::CommandStatus> s = b.bridge.status("arm", "c5");
  ASSERT_TRUE(isState(s, execution::CommandState::kRejected));
  EXPECT_NE(s->message.find("no action server of /arm/joint_trajectory_controller/follow_joint_trajectory"),
            std::string::npos)
      << s->message;
  // A robot the scene does not have.
  b.bridge.sendGripper({"nobody", "g3", true});
  s = b.bridge.status("nobody", "g3");
  ASSERT_TRUE(isState(s, execution::CommandState::kRejected));
  EXPECT_NE(s->message.find("not a ROS 2 robot of the scene"), std::string::npos) << s->message;
}

TEST(Ros2Profile, BadEndpointNamesAreRefused) {
  Bridge b(116);
  ros2::RobotEndpoints e = endpoints("arm");
  e.joint_states = "arm/joint_states";  // relative
  try {
    b.bridge.setRos2Robots({e});
    FAIL() << "a relative name was taken";
  } catch (const ValidationError& err) {
    EXPECT_NE(std::string(err.what()).find("joint states topic 'arm/joint_states' is not an absolute ROS 2 name"),
              std::string::npos)
        << err.what();
  }
  e = endpoints("arm");
  e.gripper_topic = "/arm/gripper/commands";  // and an action too
  EXPECT_THROW(b.bridge.setRos2Robots({e}), ValidationError);
}

}  // namespace
}  // namespace kvp::e2e
