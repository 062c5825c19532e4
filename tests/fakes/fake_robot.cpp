// kvp-fake-robot: simulates every robot of a scene on DDS, built on
// libkvpdriver. Each robot starts at its home configuration, follows
// trajectories in real time (scaled by --speed), publishes JointState at
// --rate Hz and CommandStatus (ACCEPTED, EXECUTING with progress, SUCCEEDED,
// FAILED when stopped or superseded, REJECTED with the reason).
//
// --dds-profile ros2 speaks ROS 2 instead of KVP's topics (docs/ros2.md):
// each robot serves, on its scene ROS 2 names, what ros2_control's
// joint_state_broadcaster, joint_trajectory_controller and a gripper action
// controller offer (JointState, the FollowJointTrajectory action and the
// joint_trajectory topic, the GripperCommand action or topic), through
// kvp_ros2's ControllerServer with rmw_fastrtps's request/reply pairing.
// A goal's command id is its goal id in hex; a cancel is a stop.
//
// --robot NAME (repeatable) simulates only those robots of the scene, so that
// each arm can have its own process. Every command line of the log ends with
// "at T", T the system clock in seconds (one clock for every process), and a
// trajectory that ends says "succeeded ROBOT ID at T".
//
// Faults (on every robot, or only on --fault-robot):
//   --drop-after S   S s after the first trajectory: publish nothing more, ignore commands
//   --reject N       answer the N-th trajectory (1-based, counting those sent to the
//                    robots with faults, in the order they came) with REJECTED
//   --stall-after S  S s into each motion: stop moving, keep reporting state and EXECUTING
//
// Exit codes: 0 on SIGINT/SIGTERM or after --exit-after; 2 on bad flags or scene.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"
#include "driver/driver.h"
#include "kvp/scene.h"
#include "ros2/scene_endpoints.h"
#include "trajectory_player.h"

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop.store(true); }

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// " at T": the system clock, seconds since the Unix epoch, to the microsecond.
std::string at() {
  const double t = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  char text[40];
  std::snprintf(text, sizeof text, " at %.6f", t);
  return text;
}

struct Robot {
  std::string name;
  std::vector<std::string> joints;
  std::vector<double> q, v;
  std::optional<kvp::dds::JointTrajectory> active;
  std::vector<std::size_t> active_index;  // trajectory joint -> robot joint
  Clock::time_point started;
  Clock::time_point last_progress;
  struct Grip {
    std::string command_id;
    Clock::time_point due;
  };
  std::vector<Grip> grips;
  bool fault = false;
};

struct Options {
  std::string scene;
  int domain = 0;
  double speed = 1.0;
  double rate = 100.0;
  double gripper_time = 0.2;  // s (before --speed) a gripper command takes
  double drop_after = -1, stall_after = -1, exit_after = -1;
  int reject = 0;
  std::string fault_robot;
  std::vector<std::string> only;  // --robot: simulate these (all when empty)
  std::string profile = "kvp";    // kvp | ros2
  double start_tolerance = 0.1;
};

class FakeRobot {
 public:
  FakeRobot(const kvp::Scene& scene, const Options& o) : o_(o) {
    for (const kvp::RobotDecl& r : scene.robots()) {
      if (!o.only.empty() && std::find(o.only.begin(), o.only.end(), r.name) == o.only.end()) continue;
      Robot robot;
      robot.name = r.name;
      for (int i = 0; i < r.model->variableCount(); ++i) {
        robot.joints.push_back(r.model->joint(r.model->variableJoint(i)).name);
        robot.q.push_back(r.home_q[i]);
      }
      robot.v.assign(robot.q.size(), 0.0);
      robot.fault = o.fault_robot.empty() || o.fault_robot == r.name;
      names_.push_back(r.name);
      robots_.emplace(r.name, std::move(robot));
    }
    if (o.profile == "ros2") {
      participant_ = std::make_unique<kvp::dds::Participant>(o.domain, "kvp-fake-robot");
      for (const kvp::ros2::RobotEndpoints& e : kvp::ros2::sceneEndpoints(scene)) {
        if (!robots_.count(e.robot)) continue;
        kvp::ros2::ControllerServer::Callbacks callbacks;
        callbacks.on_trajectory = [this](const kvp::dds::JointTrajectory& t) { onTrajectory(t); };
        callbacks.on_gripper = [this](const kvp::dds::GripperCommand& g) { onGripper(g); };
        controllers_.emplace(e.robot, std::make_unique<kvp::ros2::ControllerServer>(*participant_, e, callbacks));
      }
      for (const std::string& name : names_)
        if (!controllers_.count(name))
          throw kvp::ValidationError("robot " + name +
                                     " has no ROS 2 names (its name is not a ROS 2 name: "
                                     "give robots[].ros2.namespace in the scene)");
      return;
    }
    kvp::driver::DriverCallbacks callbacks;
    callbacks.on_trajectory = [this](const kvp::dds::JointTrajectory& t) { onTrajectory(t); };
    callbacks.on_gripper = [this](const kvp::dds::GripperCommand& g) { onGripper(g); };
    driver_ = std::make_unique<kvp::driver::Driver>(kvp::driver::DriverOptions{o.domain, "kvp-fake-robot", names_},
                                                    std::move(callbacks));
  }

  void run() {
    const auto period = std::chrono::duration<double>(1.0 / o_.rate);
    const Clock::time_point begin = Clock::now();
    auto next = Clock::now();
    while (!g_stop.load() && (o_.exit_after < 0 || since(begin) < o_.exit_after)) {
      {
        std::lock_guard lock(mutex_);
        for (auto& [name, r] : robots_) step(r);
      }
      next += std::chrono::duration_cast<Clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  }

 private:
  bool dropped(const Robot& r) const {
    return r.fault && o_.drop_after >= 0 && first_ && since(*first_) > o_.drop_after;
  }

  void status(const Robot& r, const std::string& id, kvp::dds::CommandState s, double progress,
              const std::string& message = "") {
    if (dropped(r)) return;
    if (driver_)
      driver_->reportStatus(r.name, id, s, progress, message);
    else
      controllers_.at(r.name)->reportStatus(id, s, progress, message);
  }

  void onTrajectory(const kvp::dds::JointTrajectory& t) {
    std::lock_guard lock(mutex_);
    Robot& r = robots_.at(t.robot);
    if (dropped(r)) return;
    if (t.points.empty()) {
      if (r.active) status(r, r.active->command_id, kvp::dds::CommandState::kFailed, 0.0, "stopped by " + t.command_id);
      r.active.reset();
      r.v.assign(r.v.size(), 0.0);
      std::cout << "stop " << r.name << " " << t.command_id << at() << std::endl;
      status(r, t.command_id, kvp::dds::CommandState::kSucceeded, 1.0);
      return;
    }
    faulted_trajectories_ += r.fault;
    if (!first_) first_ = Clock::now();
    std::cout << "trajectory " << r.name << " " << t.command_id << " " << t.points.size() << " points "
              << t.points.back().time_from_start << " s" << at() << std::endl;
    if (r.fault && faulted_trajectories_ == o_.reject) {
      status(r, t.command_id, kvp::dds::CommandState::kRejected, 0.0,
             "fault injection: --reject " + std::to_string(o_.reject));
      return;
    }
    std::vector<std::size_t> index;
    for (const std::string& n : t.names) {
      auto it = std::find(r.joints.begin(), r.joints.end(), n);
      if (it == r.joints.end()) {
        status(r, t.command_id, kvp::dds::CommandState::kRejected, 0.0,
               "robot " + r.name + " has no joint '" + n + "'");
        return;
      }
      index.push_back(static_cast<std::size_t>(it - r.joints.begin()));
    }
    for (std::size_t j = 0; j < index.size(); ++j) {
      const double off = std::abs(t.points.front().positions[j] - r.q[index[j]]);
      if (off > o_.start_tolerance) {
        status(r, t.command_id, kvp::dds::CommandState::kRejected, 0.0,
               "trajectory starts " + std::to_string(off) + " from the current state at joint " + t.names[j]);
        return;
      }
    }
    if (r.active)
      status(r, r.active->command_id, kvp::dds::CommandState::kFailed, 0.0, "superseded by " + t.command_id);
    r.active = t;
    r.active_index = std::move(index);
    r.started = r.last_progress = Clock::now();
    status(r, t.command_id, kvp::dds::CommandState::kAccepted, 0.0);
    status(r, t.command_id, kvp::dds::CommandState::kExecuting, 0.0);
  }

  void onGripper(const kvp::dds::GripperCommand& g) {
    std::lock_guard lock(mutex_);
    Robot& r = robots_.at(g.robot);
    if (dropped(r)) return;
    std::cout << "gripper " << r.name << " " << g.command_id << (g.close ? " close" : " open") << at() << std::endl;
    status(r, g.command_id, kvp::dds::CommandState::kAccepted, 0.0);
    r.grips.push_back({g.command_id, Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                        std::chrono::duration<double>(o_.gripper_time / o_.speed))});
  }

  void step(Robot& r) {
    if (dropped(r)) return;
    for (auto it = r.grips.begin(); it != r.grips.end();) {
      if (Clock::now() >= it->due) {
        status(r, it->command_id, kvp::dds::CommandState::kSucceeded, 1.0);
        it = r.grips.erase(it);
      } else {
        ++it;
      }
    }
    if (r.active) {
      const kvp::dds::JointTrajectory& t = *r.active;
      double wall = since(r.started);
      if (r.fault && o_.stall_after >= 0) wall = std::min(wall, o_.stall_after);
      const double time = wall * o_.speed, total = t.points.back().time_from_start;
      const kvp::fakes::PlayedState s = kvp::fakes::play(t, time);
      const bool stalled = r.fault && o_.stall_after >= 0 && since(r.started) >= o_.stall_after;
      for (std::size_t j = 0; j < r.active_index.size(); ++j) {
        r.q[r.active_index[j]] = s.positions[j];
        r.v[r.active_index[j]] = stalled ? 0.0 : s.velocities[j] * o_.speed;
      }
      if (time >= total) {
        std::cout << "succeeded " << r.name << " " << t.command_id << at() << std::endl;
        status(r, t.command_id, kvp::dds::CommandState::kSucceeded, 1.0);
        r.active.reset();
        r.v.assign(r.v.size(), 0.0);
      } else if (since(r.last_progress) >= 0.1) {
        r.last_progress = Clock::now();
        status(r, t.command_id, kvp::dds::CommandState::kExecuting, total > 0 ? time / total : 1.0);
      }
    }
    const kvp::dds::JointState state{r.name, r.joints, r.q, r.v, 0};
    if (driver_)
      driver_->publishState(state);
    else
      controllers_.at(r.name)->publishState(state);
  }

  Options o_;
  std::mutex mutex_;
  std::vector<std::string> names_;
  std::map<std::string, Robot> robots_;
  std::unique_ptr<kvp::driver::Driver> driver_;                                      // --dds-profile kvp
  std::unique_ptr<kvp::dds::Participant> participant_;                               // --dds-profile ros2
  std::map<std::string, std::unique_ptr<kvp::ros2::ControllerServer>> controllers_;  // robot -> its controllers
  int faulted_trajectories_ = 0;  // trajectories sent to the robots with faults
  std::optional<Clock::time_point> first_;
};

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"kvp-fake-robot: every robot of a scene, simulated on DDS"};
  app.add_option("--scene", o.scene, "scene file (JSON)")->required()->check(CLI::ExistingFile);
  app.add_option("--dds-domain", o.domain, "DDS domain id")->required()->check(CLI::Range(0, 232));
  app.add_option("--speed", o.speed, "time scale: 2 plays trajectories twice as fast")->check(CLI::Range(1e-3, 1000.0));
  app.add_option("--rate", o.rate, "JointState rate (Hz)")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--gripper-time", o.gripper_time, "s a gripper command takes (before --speed; default 0.2)")
      ->check(CLI::Range(0.0, 60.0));
  app.add_option("--drop-after", o.drop_after, "s after the first trajectory: stop publishing")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--reject", o.reject, "reject the N-th trajectory of the robots with faults (1-based)")
      ->check(CLI::PositiveNumber);
  app.add_option("--stall-after", o.stall_after, "s into each motion: stop moving")->check(CLI::NonNegativeNumber);
  app.add_option("--fault-robot", o.fault_robot, "apply the faults to this robot only");
  app.add_option("--robot", o.only, "simulate only this robot of the scene (repeatable)");
  app.add_option("--dds-profile", o.profile, "kvp (KVP's topics) or ros2 (ROS 2's topics and actions)")
      ->check(CLI::IsMember({"kvp", "ros2"}));
  app.add_option("--start-tolerance", o.start_tolerance, "reject trajectories starting farther (rad) from the state")
      ->check(CLI::PositiveNumber);
  app.add_option("--exit-after", o.exit_after, "exit after S s (tests)")->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  try {
    const kvp::Scene scene = kvp::Scene::fromFile(o.scene);
    if (scene.robots().empty()) throw kvp::ValidationError(o.scene + ": no robots to simulate");
    for (const std::string& name : o.only) {
      bool found = false;
      for (const kvp::RobotDecl& r : scene.robots()) found |= r.name == name;
      if (!found) throw kvp::ValidationError("--robot " + name + ": no such robot in " + o.scene);
    }
    if (!o.fault_robot.empty()) {
      bool found = false;
      for (const kvp::RobotDecl& r : scene.robots()) found |= r.name == o.fault_robot;
      if (!found) throw kvp::ValidationError("--fault-robot " + o.fault_robot + ": no such robot in " + o.scene);
    }
    FakeRobot robot(scene, o);
    std::cout << "kvp-fake-robot: ready on DDS domain " << o.domain << " (" << o.profile << "):";
    for (const kvp::RobotDecl& r : scene.robots())
      if (o.only.empty() || std::find(o.only.begin(), o.only.end(), r.name) != o.only.end()) std::cout << " " << r.name;
    std::cout << std::endl;
    robot.run();
  } catch (const kvp::Error& e) {
    std::cerr << "kvp-fake-robot: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
