// bench_dds_profiles: kvp-server's two DDS profiles side by side, in one
// run, against kvp-fake-robot in its own process (the bartender's left arm,
// states at 500 Hz): KVP's topics (kvp) and ROS 2's (ros2: sensor_msgs
// JointState, FollowJointTrajectory goals). Per profile it prints
//   state -> world model   the robot's stamp to the DdsBridge's update
//   command -> robot       DdsBridge::sendTrajectory to the robot's log line
//                          (both on the system clock)
//   command -> SUCCEEDED   sendTrajectory to the status in the bridge, for a
//                          trajectory of 10 ms (so 10 ms of it is motion)
// over N commands (argument 1, default 200), and the ros2 / kvp ratios.
// UDP loopback (KVP_DDS_TRANSPORT unset).

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <regex>
#include <sstream>
#include <thread>

#include "../../e2e/child_process.h"
#include "ros2/scene_endpoints.h"
#include "server/dds_bridge.h"

namespace {

using namespace std::chrono_literals;
using kvp::e2e::ChildProcess;

double wallSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Figures {
  std::vector<double> state_ms, command_ms, succeeded_ms;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

Figures run(kvp::server::DdsProfile profile, int domain, int commands) {
  const std::string scene_file = KVP_SOURCE_DIR "/models/bartender/scene.json";
  const std::string name = profile == kvp::server::DdsProfile::kKvp ? "kvp" : "ros2";
  const std::string log = std::filesystem::temp_directory_path() / ("bench_dds_" + name + ".log");
  ChildProcess robot({KVP_BINARY_DIR "/bin/kvp-fake-robot", "--scene", scene_file, "--dds-domain",
                      std::to_string(domain), "--robot", "arm_left", "--rate", "500", "--dds-profile", name},
                     log);
  kvp::server::DdsBridge bridge(domain, 0.5, 60.0, profile);
  const kvp::Scene scene = kvp::Scene::fromFile(scene_file);
  bridge.setRos2Robots(kvp::ros2::sceneEndpoints(scene));
  if (!bridge.waitForDrivers(1, 20s)) throw std::runtime_error(name + ": no robot on DDS: " + robot.log());
  std::optional<kvp::execution::RobotState> state;
  for (int i = 0; i < 2000 && !state; ++i, std::this_thread::sleep_for(10ms)) state = bridge.state("arm_left");
  if (!state) throw std::runtime_error(name + ": no joint state");
  std::this_thread::sleep_for(500ms);  // past discovery

  Figures f;
  std::vector<double> sent;
  for (int i = 0; i < commands; ++i) {
    state = bridge.state("arm_left");
    kvp::execution::TrajectoryCommand c{"arm_left", "b" + std::to_string(i), state->names, {}};
    for (double t : {0.0, 0.01}) {
      kvp::motion::TrajectorySample p;
      p.time = t;
      p.position = Eigen::Map<const Eigen::VectorXd>(state->positions.data(),
                                                     static_cast<Eigen::Index>(state->positions.size()));
      p.velocity = Eigen::VectorXd::Zero(p.position.size());
      p.acceleration = Eigen::VectorXd::Zero(p.position.size());
      c.points.push_back(p);
    }
    const auto start = std::chrono::steady_clock::now();
    sent.push_back(wallSeconds());
    bridge.sendTrajectory(c);
    while (true) {
      std::optional<kvp::execution::CommandStatus> s = bridge.status("arm_left", c.command_id);
      if (s && s->state == kvp::execution::CommandState::kSucceeded) break;
      if (s &&
          (s->state == kvp::execution::CommandState::kFailed || s->state == kvp::execution::CommandState::kRejected))
        throw std::runtime_error(name + ": command " + c.command_id + " " + s->message);
      if (std::chrono::steady_clock::now() - start > 10s)
        throw std::runtime_error(name + ": no answer to " + c.command_id);
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    f.succeeded_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  // The robot's log: "trajectory arm_left ID N points D s at T", one per command, in order.
  static const std::regex line(R"(^trajectory arm_left \S+ \d+ points \S+ s at ([0-9.]+)$)");
  std::istringstream in(robot.log());
  std::size_t k = 0;
  for (std::string text; std::getline(in, text) && k < sent.size();) {
    std::smatch m;
    if (std::regex_match(text, m, line)) f.command_ms.push_back((std::stod(m[1]) - sent[k++]) * 1e3);
  }
  for (std::int64_t ns : bridge.stateLatencies()) f.state_ms.push_back(static_cast<double>(ns) / 1e6);
  return f;
}

void print(const std::string& what, const std::vector<double>& kvp, const std::vector<double>& ros2) {
  std::printf("%-22s | %8.3f %8.3f %8.3f | %8.3f %8.3f %8.3f | %6.2f\n", what.c_str(), percentile(kvp, 0.5),
              percentile(kvp, 0.9), percentile(kvp, 0.99), percentile(ros2, 0.5), percentile(ros2, 0.9),
              percentile(ros2, 0.99), percentile(kvp, 0.5) > 0 ? percentile(ros2, 0.5) / percentile(kvp, 0.5) : 0.0);
}

}  // namespace

int main(int argc, char** argv) {
  const int commands = argc > 1 ? std::max(1, std::atoi(argv[1])) : 200;
  try {
    const Figures kvp = run(kvp::server::DdsProfile::kKvp, 192, commands);
    const Figures ros2 = run(kvp::server::DdsProfile::kRos2, 193, commands);
    std::printf("DDS profiles, kvp-fake-robot in its own process, UDP loopback, %d commands, ms\n", commands);
    std::printf("%-22s | %8s %8s %8s | %8s %8s %8s | %6s\n", "", "kvp p50", "p90", "p99", "ros2 p50", "p90", "p99",
                "ratio");
    print("state -> world model", kvp.state_ms, ros2.state_ms);
    print("command -> robot", kvp.command_ms, ros2.command_ms);
    print("command -> SUCCEEDED", kvp.succeeded_ms, ros2.succeeded_ms);
    std::printf("(samples: state %zu / %zu, command %zu / %zu)\n", kvp.state_ms.size(), ros2.state_ms.size(),
                kvp.command_ms.size(), ros2.command_ms.size());
  } catch (const std::exception& e) {
    std::cerr << "bench_dds_profiles: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
