// The ros2 DDS profile against another DDS implementation: kvp-server
// --dds-profile ros2 with the bartender scene, and each arm a ROS 2 robot
// written with Cyclone DDS from ROS 2's wire types (kvp-cyclone-ros2-robot:
// its own IDL, compiled with idlc; no action server, so trajectories go on
// the controller's joint_trajectory topic and are judged from the joint
// states). Domain 117.
//
// What is exchanged: sensor_msgs/JointState (BEST_EFFORT) into GET
// /v1/robots; POST /v1/robots/arm_left/move as a trajectory_msgs/
// JointTrajectory for the arm's joints ending at the target, followed, and
// the move's execution succeeds; a robot that does not follow fails the
// move, with why.

#include <gtest/gtest.h>

#include <regex>
#include <sstream>

#include "kvp/scene.h"
#include "server_process.h"

namespace kvp::e2e {
namespace {

// A Cyclone DDS ROS 2 robot for scene robot `robot`: its joints at home.
std::vector<std::string> cycloneRobot(const Scene& scene, const std::string& robot, bool stuck = false) {
  std::vector<std::string> args{kBin + "kvp-cyclone-ros2-robot"};
  if (stuck) args.push_back("--stuck");
  args.insert(args.end(), {"117", "/" + robot, "120"});
  for (const RobotDecl& r : scene.robots()) {
    if (r.name != robot) continue;
    for (int i = 0; i < r.model->variableCount(); ++i)
      args.push_back(r.model->joint(r.model->variableJoint(i)).name + "=" + std::to_string(r.home_q[i]));
  }
  return args;
}

// The last "trajectory ..." line of a robot's log: its joints and end point.
struct Received {
  std::vector<std::string> joints;
  std::vector<double> end;
};
std::optional<Received> lastTrajectory(const std::string& log) {
  static const std::regex line(R"(^trajectory \d+ points, joints ([^,]+), end ([^a]+) at )");
  std::optional<Received> out;
  std::istringstream in(log);
  for (std::string text; std::getline(in, text);) {
    std::smatch m;
    if (!std::regex_search(text, m, line)) continue;
    Received r;
    std::istringstream joints(m[1].str()), end(m[2].str());
    for (std::string j; joints >> j;) r.joints.push_back(j);
    for (double v; end >> v;) r.end.push_back(v);
    out = r;
  }
  return out;
}

TEST(Ros2Interop, CycloneRobotsSeenAndMovedOverRos2Topics) {
  const Scene scene = Scene::fromFile(kScene);
  ChildProcess left(cycloneRobot(scene, "arm_left"), kOut + "ros2_interop_left.log");
  ChildProcess right(cycloneRobot(scene, "arm_right", /*stuck=*/true), kOut + "ros2_interop_right.log");
  Server server("ros2_interop", 117, true, {"--dds-profile", "ros2"});

  // Both arms' JointState in the world model, joints by name.
  Reply robots = server.waitFor(
      "/v1/robots",
      [](const Reply& r) {
        int live = 0;
        for (const json& robot : r.body.value("robots", json::array())) live += robot.value("live", false);
        return live == 2;
      },
      30s);
  ASSERT_EQ(robots.status, 200) << server.log();
  json arm;
  for (const json& r : robots.body["robots"])
    if (r.value("robot", "") == "arm_left") arm = r;
  ASSERT_TRUE(arm.is_object()) << robots.body.dump() << server.log() << left.log();
  const RobotDecl& decl = scene.robots().front().name == "arm_left" ? scene.robots()[0] : scene.robots()[1];
  ASSERT_EQ(arm["joints"].size(), static_cast<std::size_t>(decl.model->variableCount())) << arm.dump();
  const std::string joint = arm["joints"][0]["name"];
  EXPECT_NEAR(arm["joints"][0]["position"].get<double>(), decl.home_q[0], 1e-6) << arm.dump();

  // A move: a JointTrajectory on the controller's topic, ending at the target.
  const double target = arm["joints"][0]["position"].get<double>() + 0.2;
  Reply move = server.call("POST", "/v1/robots/arm_left/move", {{"joints", {{joint, target}}}, {"speed", 4}});
  ASSERT_EQ(move.status, 202) << move.body.dump() << server.log();
  json moved = server.waitFor("/v1/executions/" + move.body["execution_id"].get<std::string>(), ended, 60s).body;
  ASSERT_EQ(moved.value("state", ""), "succeeded") << moved.dump(1) << server.log() << left.log();
  std::optional<Received> got = lastTrajectory(left.log());
  ASSERT_TRUE(got) << left.log();
  ASSERT_FALSE(got->joints.empty());
  EXPECT_EQ(got->joints.front(), joint) << left.log();
  ASSERT_EQ(got->end.size(), got->joints.size()) << left.log();
  EXPECT_NEAR(got->end.front(), target, 1e-6) << left.log();
  Reply after = server.waitFor(
      "/v1/robots",
      [&](const Reply& r) {
        for (const json& robot : r.body.value("robots", json::array()))
          if (robot.value("robot", "") == "arm_left")
            return std::abs(robot["joints"][0]["position"].get<double>() - target) < 1e-3;
        return false;
      },
      5s);
  EXPECT_EQ(after.status, 200);

  // The right arm hears its trajectory but does not follow: the move fails,
  // once the goal time tolerance has passed, and says where the arm is.
  json right_arm;
  for (const json& r : robots.body["robots"])
    if (r.value("robot", "") == "arm_right") right_arm = r;
  const std::string right_joint = right_arm["joints"][0]["name"];
  Reply stuck =
      server.call("POST", "/v1/robots/arm_right/move",
                  {{"joints", {{right_joint, right_arm["joints"][0]["position"].get<double>() - 0.2}}}, {"speed", 4}});
  ASSERT_EQ(stuck.status, 202) << stuck.body.dump();
  json failed = server.waitFor("/v1/executions/" + stuck.body["execution_id"].get<std::string>(), ended, 60s).body;
  EXPECT_EQ(failed.value("state", ""), "failed") << failed.dump(1);
  EXPECT_NE(failed.value("reason", "").find("from the trajectory's end"), std::string::npos) << failed.dump(1);
  EXPECT_TRUE(lastTrajectory(right.log())) << right.log();
}

}  // namespace
}  // namespace kvp::e2e
