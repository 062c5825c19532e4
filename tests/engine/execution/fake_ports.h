#pragma once
// In-memory RobotPort and VisionPort for executor tests: robots follow
// trajectories in real time (linear between the commanded points), computed
// lazily on each call, with faults to inject. No DDS, no threads.

#include <Eigen/Core>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "execution/ports.h"

namespace kvp::execution::test {

class FakeRobots : public RobotPort {
 public:
  struct Faults {
    int reject_nth = 0;      // the n-th trajectory (1-based) is REJECTED
    int fail_nth = 0;        // the n-th trajectory FAILs half way
    double drop_after = -1;  // s after the first trajectory: state stops arriving (drop_robot)
    std::string drop_robot;
    double stall_after = -1;     // s into each motion: the robot freezes, still reporting state
    double stray = 0.0;          // rad added to the first joint while moving
    bool never_succeed = false;  // motions finish but never report SUCCEEDED
  };

  void addRobot(const std::string& robot, std::vector<std::string> names, const Eigen::VectorXd& q) {
    std::lock_guard lock(mutex_);
    robots_[robot] = Sim{std::move(names), q, {}, {}, false};
  }
  Faults faults;

  std::vector<std::string> robots() const override {
    std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    for (const auto& [n, r] : robots_) out.push_back(n);
    return out;
  }

  std::optional<RobotState> state(const std::string& robot) const override {
    std::lock_guard lock(mutex_);
    advance();
    auto it = robots_.find(robot);
    if (it == robots_.end()) return std::nullopt;
    RobotState s;
    s.names = it->second.names;
    s.positions.assign(it->second.q.data(), it->second.q.data() + it->second.q.size());
    s.received = Clock::now();
    if (dropped(robot))
      s.received =
          *first_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(faults.drop_after));
    return s;
  }

  void sendTrajectory(const TrajectoryCommand& c) override {
    std::lock_guard lock(mutex_);
    advance();
    received_.push_back(c);
    if (!robots_.count(c.robot)) return;
    Sim& r = robots_.at(c.robot);
    if (c.points.empty()) {  // stop
      if (r.active) statuses_[key(c.robot, r.active->command_id)] = {CommandState::kFailed, 0.0, "stopped"};
      r.active.reset();
      statuses_[key(c.robot, c.command_id)] = {CommandState::kSucceeded, 1.0, ""};
      return;
    }
    if (dropped(c.robot)) return;
    ++trajectories_;
    if (!first_) first_ = Clock::now();
    if (trajectories_ == faults.reject_nth) {
      statuses_[key(c.robot, c.command_id)] = {CommandState::kRejected, 0.0, "joint limits"};
      return;
    }
    r.active = c;
    r.start = Clock::now();
    r.fail = trajectories_ == faults.fail_nth;
    statuses_[key(c.robot, c.command_id)] = {CommandState::kExecuting, 0.0, ""};
  }

  void sendGripper(const GripperCommand& c) override {
    std::lock_guard lock(mutex_);
    grippers_.push_back(c);
    statuses_[key(c.robot, c.command_id)] = {CommandState::kSucceeded, 1.0, ""};
  }

  std::optional<CommandStatus> status(const std::string& robot, const std::string& id) const override {
    std::lock_guard lock(mutex_);
    advance();
    auto it = statuses_.find(key(robot, id));
    if (it == statuses_.end()) return std::nullopt;
    return it->second;
  }

  std::vector<TrajectoryCommand> received() const {
    std::lock_guard lock(mutex_);
    return received_;
  }
  std::vector<GripperCommand> grippers() const {
    std::lock_guard lock(mutex_);
    return grippers_;
  }
  // Stops (zero-point trajectories) received by `robot`.
  int stops(const std::string& robot) const {
    int n = 0;
    for (const TrajectoryCommand& c : received())
      if (c.robot == robot && c.points.empty()) ++n;
    return n;
  }
  int motions(const std::string& robot) const {
    int n = 0;
    for (const TrajectoryCommand& c : received())
      if (c.robot == robot && !c.points.empty()) ++n;
    return n;
  }
  Eigen::VectorXd q(const std::string& robot) const {
    std::lock_guard lock(mutex_);
    advance();
    return robots_.at(robot).q;
  }

 private:
  struct Sim {
    std::vector<std::string> names;
    Eigen::VectorXd q;
    std::optional<TrajectoryCommand> active;
    Clock::time_point start;
    bool fail = false;
  };
  static std::string key(const std::string& r, const std::string& id) { return r + "\n" + id; }

  bool dropped(const std::string& robot) const {
    return faults.drop_after >= 0 && first_ && (faults.drop_robot.empty() || faults.drop_robot == robot) &&
           std::chrono::duration<double>(Clock::now() - *first_).count() > faults.drop_after;
  }

  void advance() const {
    for (auto& [name, r] : robots_) {
      if (!r.active || dropped(name)) continue;
      const TrajectoryCommand& c = *r.active;
      double t = std::chrono::duration<double>(Clock::now() - r.start).count();
      const double total = c.points.back().time;
      if (faults.stall_after >= 0) t = std::min(t, faults.stall_after);
      if (r.fail && t > total / 2) {
        statuses_[key(name, c.command_id)] = {CommandState::kFailed, 0.5, "collision detected"};
        r.active.reset();
        continue;
      }
      Eigen::VectorXd p = c.points.back().position;
      for (std::size_t i = 1; i < c.points.size(); ++i) {
        if (t <= c.points[i].time) {
          const double a = (t - c.points[i - 1].time) / (c.points[i].time - c.points[i - 1].time);
          p = c.points[i - 1].position + std::clamp(a, 0.0, 1.0) * (c.points[i].position - c.points[i - 1].position);
          break;
        }
      }
      if (faults.stray != 0.0 && t < total) p[0] += faults.stray;
      for (std::size_t j = 0; j < c.names.size(); ++j)
        for (std::size_t k = 0; k < r.names.size(); ++k)
          if (r.names[k] == c.names[j]) r.q[static_cast<Eigen::Index>(k)] = p[static_cast<Eigen::Index>(j)];
      if (t >= total) {
        if (!faults.never_succeed) statuses_[key(name, c.command_id)] = {CommandState::kSucceeded, 1.0, ""};
        r.active.reset();
      } else {
        statuses_[key(name, c.command_id)] = {CommandState::kExecuting, t / total, ""};
      }
    }
  }

  mutable std::mutex mutex_;
  mutable std::map<std::string, Sim> robots_;
  mutable std::map<std::string, CommandStatus> statuses_;
  std::vector<TrajectoryCommand> received_;
  std::vector<GripperCommand> grippers_;
  int trajectories_ = 0;
  std::optional<Clock::time_point> first_;
};

class FakeVision : public VisionPort {
 public:
  // (object, attribute) -> value published in detections.
  std::map<std::pair<std::string, std::string>, std::string> attributes;
  // fluent -> value answered to sense requests.
  std::map<std::string, std::string> truth;
  std::vector<std::string> seen;

  std::optional<SensedValue> attribute(const std::string& object, const std::string& name) const override {
    std::lock_guard lock(mutex_);
    auto it = attributes.find({object, name});
    if (it == attributes.end()) return std::nullopt;
    return SensedValue{it->second, 1.0};
  }
  std::vector<std::string> objects() const override {
    std::lock_guard lock(mutex_);
    return seen;
  }
  void requestSense(const std::string& id, const std::string& fluent) override {
    std::lock_guard lock(mutex_);
    requests.push_back(fluent);
    auto it = truth.find(fluent);
    if (it != truth.end()) answers[id] = it->second;
  }
  std::optional<SensedValue> senseResult(const std::string& id) const override {
    std::lock_guard lock(mutex_);
    auto it = answers.find(id);
    if (it == answers.end()) return std::nullopt;
    return SensedValue{it->second, 1.0};
  }
  void see(const std::string& object) {
    std::lock_guard lock(mutex_);
    seen.push_back(object);
  }
  std::vector<std::string> requests;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::string> answers;
};

}  // namespace kvp::execution::test
