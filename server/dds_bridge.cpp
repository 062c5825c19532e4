#include "server/dds_bridge.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "dds/validate.h"

namespace kvp::server {

namespace {

constexpr std::size_t kLatencyWindow = 10000;

execution::CommandState toExecution(dds::CommandState s) {
  switch (s) {
    case dds::CommandState::kAccepted: return execution::CommandState::kAccepted;
    case dds::CommandState::kExecuting: return execution::CommandState::kExecuting;
    case dds::CommandState::kSucceeded: return execution::CommandState::kSucceeded;
    case dds::CommandState::kFailed: return execution::CommandState::kFailed;
    case dds::CommandState::kRejected: return execution::CommandState::kRejected;
  }
  return execution::CommandState::kFailed;
}

bool terminal(execution::CommandState s) {
  return s == execution::CommandState::kSucceeded || s == execution::CommandState::kFailed ||
         s == execution::CommandState::kRejected;
}

double seconds(execution::Clock::duration d) { return std::chrono::duration<double>(d).count(); }

template <class T>
bool valid(const T& sample, std::atomic<std::int64_t>& invalid) {
  try {
    dds::validate(sample);
    return true;
  } catch (const ValidationError&) {
    ++invalid;
    return false;
  }
}

}  // namespace

template <typename Table, typename Stamp, typename MayForget>
bool DdsBridge::makeRoom(Table& table, std::size_t bound, Stamp stamp, double silent, MayForget may_forget) {
  if (table.size() < bound) return true;
  auto stalest = table.end();
  for (auto it = table.begin(); it != table.end(); ++it) {
    if (may_forget(it->first) && (stalest == table.end() || stamp(it->second) < stamp(stalest->second))) stalest = it;
  }
  if (stalest == table.end()) return false;
  if (std::chrono::duration<double>(execution::Clock::now() - stamp(stalest->second)).count() <= silent) return false;
  table.erase(stalest);
  ++forgotten_;
  return true;
}

void DdsBridge::onState(const dds::JointState& s) {
  if (!valid(s, invalid_)) return;
  std::optional<std::string> warning;
  {
    std::lock_guard lock(mutex_);
    auto found = robots_.find(s.robot);
    const auto arrived = [](const Robot& r) { return r.arrived; };
    const auto never_commanded = [this](const std::string& robot) { return !commands_.count(robot); };
    if (found == robots_.end() && !makeRoom(robots_, kMaxRobots, arrived, live_timeout_, never_commanded)) {
      warning = dropped("state of robot '" + s.robot.substr(0, 64) + "': already " + std::to_string(kMaxRobots) +
                        " robots (DdsBridge::kMaxRobots)");
    } else {
      if (found == robots_.end()) found = robots_.emplace(s.robot, Robot{}).first;
      Robot& r = found->second;
      r.info.robot = s.robot;
      r.info.names = s.names;
      r.info.positions = s.positions;
      r.info.velocities = s.velocities;
      r.info.stamp_ns = s.stamp_ns;
      ++r.info.samples;
      r.arrived = execution::Clock::now();
      const auto latency = static_cast<std::int64_t>(dds::nowNs() - s.stamp_ns);
      if (s.stamp_ns == 0) {
        // unstamped (a ROS 2 JointState with a zero header stamp): no latency
      } else if (latencies_.size() < kLatencyWindow) {
        latencies_.push_back(latency);
      } else {
        latencies_[latency_next_++ % kLatencyWindow] = latency;
      }
    }
  }
  if (warning) log()->warn("DDS: {}", *warning);
}

void DdsBridge::onStatus(const dds::CommandStatus& s) {
  if (!valid(s, invalid_)) return;
  std::lock_guard lock(mutex_);
  auto robot = commands_.find(s.robot);
  if (robot == commands_.end()) return;  // not a command of ours
  auto it = std::find_if(robot->second.begin(), robot->second.end(),
                         [&](const Sent& c) { return c.command_id == s.command_id; });
  if (it == robot->second.end()) return;
  // A terminal state is final: a late EXECUTING or a second answer to the
  // same command id does not undo it.
  if (it->status && terminal(it->status->state)) return;
  it->status = execution::CommandStatus{toExecution(s.state), s.progress, s.message};
}

DdsBridge::DdsBridge(int domain_id, double live_timeout, double forget_objects_after, DdsProfile profile)
    : live_timeout_(live_timeout),
      forget_objects_after_(forget_objects_after),
      profile_(profile),
      participant_(domain_id, "kvp-server"),
      sense_request_(participant_) {
  if (!(live_timeout > 0.0)) throw ValidationError("DDS bridge: live timeout must be > 0 s");
  if (!(forget_objects_after > 0.0)) throw ValidationError("DDS bridge: the object memory must be > 0 s");
  if (profile_ == DdsProfile::kKvp) {
    trajectory_ = std::make_unique<dds::Writer<dds::JointTrajectory>>(participant_);
    gripper_ = std::make_unique<dds::Writer<dds::GripperCommand>>(participant_);
    state_reader_ =
        std::make_unique<dds::Reader<dds::JointState>>(participant_, [this](const dds::JointState& s) { onState(s); });
    status_reader_ = std::make_unique<dds::Reader<dds::CommandStatus>>(
        participant_, [this](const dds::CommandStatus& s) { onStatus(s); });
  }
  detections_reader_ = std::make_unique<dds::Reader<dds::Detections>>(participant_, [this](const dds::Detections& d) {
    if (!valid(d, invalid_)) return;
    std::vector<std::pair<ObjectInfo, bool>> seen;
    std::function<void(const ObjectInfo&, bool)> handler;
    std::vector<std::string> warnings;
    {
      std::lock_guard lock(mutex_);
      auto drop = [&](const std::string& what) {
        if (std::optional<std::string> w = dropped(what)) warnings.push_back(std::move(*w));
      };
      for (const dds::Detection& o : d.objects) {
        auto it = objects_.find(o.object);
        const bool first = it == objects_.end();
        if (first) {
          const auto seen_at = [](const Object& object) { return object.seen; };
          const auto any = [](const std::string&) { return true; };
          if (!makeRoom(objects_, kMaxObjects, seen_at, forget_objects_after_, any)) {
            drop("detection of object '" + o.object.substr(0, 64) + "' (sensor " + d.sensor.substr(0, 64) +
                 "): already " + std::to_string(kMaxObjects) + " objects (DdsBridge::kMaxObjects)");
            continue;
          }
          it = objects_.emplace(o.object, Object{}).first;
        }
        ObjectInfo& info = it->second.info;
        info.object = o.object;
        info.type = o.type;
        info.sensor = d.sensor;
        info.pose = o.pose;
        info.confidence = o.confidence;
        for (const dds::Attribute& a : o.attributes) {
          if (info.attributes.size() >= kMaxObjectAttributes && !info.attributes.count(a.name)) {
            drop("attribute '" + a.name.substr(0, 64) + "' of object '" + o.object.substr(0, 64) + "': already " +
                 std::to_string(kMaxObjectAttributes) + " attributes (DdsBridge::kMaxObjectAttributes)");
            continue;
          }
          info.attributes[a.name] = a.value;
        }
        it->second.seen = execution::Clock::now();
        seen.emplace_back(info, first);
      }
      handler = detection_handler_;
    }
    for (const std::string& w : warnings) log()->warn("DDS: {}", w);
    if (handler)
      for (const auto& [info, first] : seen) handler(info, first);
  });
  result_reader_ = std::make_unique<dds::Reader<dds::SenseResult>>(participant_, [this](const dds::SenseResult& r) {
    if (!valid(r, invalid_)) return;
    std::lock_guard lock(mutex_);
    auto it = std::find_if(sense_requests_.begin(), sense_requests_.end(),
                           [&](const SenseSent& q) { return q.request_id == r.request_id; });
    if (it != sense_requests_.end() && !it->result) it->result = execution::SensedValue{r.value, r.confidence};
  });
}

DdsBridge::~DdsBridge() {
  // Readers first: their callbacks use the maps above.
  {
    std::lock_guard lock(ros2_mutex_);
    ros2_robots_.clear();
  }
  result_reader_.reset();
  detections_reader_.reset();
  status_reader_.reset();
  state_reader_.reset();
}

void DdsBridge::onDetection(std::function<void(const ObjectInfo&, bool)> handler) {
  std::lock_guard lock(mutex_);
  detection_handler_ = std::move(handler);
}

std::vector<std::string> DdsBridge::robots() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [name, r] : robots_) out.push_back(name);
  return out;
}

std::optional<execution::RobotState> DdsBridge::state(const std::string& robot) const {
  std::lock_guard lock(mutex_);
  auto it = robots_.find(robot);
  if (it == robots_.end()) return std::nullopt;
  return execution::RobotState{it->second.info.names, it->second.info.positions, it->second.arrived};
}

void DdsBridge::sendTrajectory(const execution::TrajectoryCommand& c) {
  dds::JointTrajectory t{c.robot, c.command_id, c.names, {}};
  t.points.reserve(c.points.size());
  for (const motion::TrajectorySample& p : c.points) {
    dds::TrajectoryPoint out;
    out.positions.assign(p.position.data(), p.position.data() + p.position.size());
    out.velocities.assign(p.velocity.data(), p.velocity.data() + p.velocity.size());
    out.accelerations.assign(p.acceleration.data(), p.acceleration.data() + p.acceleration.size());
    out.time_from_start = p.time;
    t.points.push_back(std::move(out));
  }
  rememberCommand(c.robot, c.command_id);
  if (profile_ == DdsProfile::kKvp) return trajectory_->write(t);
  if (std::shared_ptr<ros2::RobotClient> robot = ros2Robot(c.robot)) return robot->sendTrajectory(t);
  onStatus({c.robot, c.command_id, dds::CommandState::kRejected, 0.0,
            "robot " + c.robot + " is not a ROS 2 robot of the scene", dds::nowNs()});
}

void DdsBridge::sendGripper(const execution::GripperCommand& c) {
  rememberCommand(c.robot, c.command_id);
  const dds::GripperCommand g{c.robot, c.command_id, c.close};
  if (profile_ == DdsProfile::kKvp) return gripper_->write(g);
  if (std::shared_ptr<ros2::RobotClient> robot = ros2Robot(c.robot)) return robot->sendGripper(g);
  onStatus({c.robot, c.command_id, dds::CommandState::kRejected, 0.0,
            "robot " + c.robot + " is not a ROS 2 robot of the scene", dds::nowNs()});
}

std::shared_ptr<ros2::RobotClient> DdsBridge::ros2Robot(const std::string& robot) const {
  std::lock_guard lock(ros2_mutex_);
  auto it = ros2_robots_.find(robot);
  return it == ros2_robots_.end() ? nullptr : it->second;
}

namespace {
bool sameEndpoints(const ros2::RobotEndpoints& a, const ros2::RobotEndpoints& b) {
  return a.robot == b.robot && a.joint_states == b.joint_states && a.trajectory_controller == b.trajectory_controller &&
         a.gripper_action == b.gripper_action && a.gripper_topic == b.gripper_topic &&
         a.gripper_open == b.gripper_open && a.gripper_closed == b.gripper_closed &&
         a.gripper_max_effort == b.gripper_max_effort && a.goal_tolerance == b.goal_tolerance &&
         a.goal_time_tolerance == b.goal_time_tolerance && a.gripper_settle == b.gripper_settle;
}
}  // namespace

void DdsBridge::setRos2Robots(const std::vector<ros2::RobotEndpoints>& robots) {
  if (profile_ != DdsProfile::kRos2) return;
  std::map<std::string, std::shared_ptr<ros2::RobotClient>> next, gone;
  {
    std::lock_guard lock(ros2_mutex_);
    for (const ros2::RobotEndpoints& e : robots) {
      auto it = ros2_robots_.find(e.robot);
      if (it != ros2_robots_.end() && sameEndpoints(it->second->endpoints(), e)) {
        next.emplace(e.robot, it->second);
        continue;
      }
      ros2::RobotClient::Callbacks callbacks;
      callbacks.on_state = [this](const dds::JointState& s) { onState(s); };
      callbacks.on_status = [this](const dds::CommandStatus& s) { onStatus(s); };
      next.emplace(e.robot, std::make_shared<ros2::RobotClient>(participant_, e, std::move(callbacks)));
      log()->info("DDS (ros2): robot {} at {}, {}", e.robot, e.joint_states, e.trajectory_controller);
    }
    for (auto& [name, client] : ros2_robots_)
      if (!next.count(name) || next.at(name) != client) gone.emplace(name, client);
    ros2_robots_ = std::move(next);
  }
  // Dropped outside the lock: a client's destructor waits for its callbacks.
  gone.clear();
}

DdsProfile ddsProfile(const std::string& name) {
  if (name == "kvp") return DdsProfile::kKvp;
  if (name == "ros2") return DdsProfile::kRos2;
  throw ValidationError("DDS profile '" + name + "': expected kvp or ros2");
}

std::optional<std::string> DdsBridge::dropped(const std::string& what) {
  ++dropped_;
  ++dropped_unlogged_;
  const auto now = execution::Clock::now();
  if (drop_logged_ && seconds(now - *drop_logged_) < kDropLogInterval) return std::nullopt;
  std::string out = "dropped " + what;
  if (dropped_unlogged_ > 1) out += " (and " + std::to_string(dropped_unlogged_ - 1) + " more since the last warning)";
  out += "; " + std::to_string(dropped_.load()) + " dropped in all";
  drop_logged_ = now;
  dropped_unlogged_ = 0;
  return out;
}

// Before the write, so that an answer cannot arrive before the command is known.
void DdsBridge::rememberCommand(const std::string& robot, const std::string& command_id) {
  std::lock_guard lock(mutex_);
  std::deque<Sent>& sent = commands_[robot];
  for (const Sent& c : sent)
    if (c.command_id == command_id) return;  // sent again: keeps its place and status
  sent.push_back({command_id, std::nullopt});
  if (sent.size() <= kKeptCommands) return;
  auto old =
      std::find_if(sent.begin(), sent.end(), [](const Sent& c) { return c.status && terminal(c.status->state); });
  sent.erase(old == sent.end() ? sent.begin() : old);
}

std::optional<execution::CommandStatus> DdsBridge::status(const std::string& robot, const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto r = commands_.find(robot);
  if (r == commands_.end()) return std::nullopt;
  for (const Sent& c : r->second)
    if (c.command_id == id) return c.status;
  return std::nullopt;
}

std::optional<execution::SensedValue> DdsBridge::attribute(const std::string& object, const std::string& name) const {
  std::lock_guard lock(mutex_);
  auto o = objects_.find(object);
  if (o == objects_.end()) return std::nullopt;
  auto a = o->second.info.attributes.find(name);
  if (a == o->second.info.attributes.end()) return std::nullopt;
  return execution::SensedValue{a->second, o->second.info.confidence};
}

std::vector<std::string> DdsBridge::objects() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [name, o] : objects_) out.push_back(name);
  return out;
}

void DdsBridge::requestSense(const std::string& id, const std::string& fluent) {
  {
    std::lock_guard lock(mutex_);
    // A repeated request (same id) keeps its place.
    bool known = false;
    for (const SenseSent& q : sense_requests_) known = known || q.request_id == id;
    if (!known) {
      sense_requests_.push_back({id, std::nullopt});
      if (sense_requests_.size() > kKeptSenseRequests) sense_requests_.pop_front();
    }
  }
  sense_request_.write({id, fluent});
}

std::optional<execution::SensedValue> DdsBridge::senseResult(const std::string& id) const {
  std::lock_guard lock(mutex_);
  for (const SenseSent& q : sense_requests_)
    if (q.request_id == id) return q.result;
  return std::nullopt;
}

std::size_t DdsBridge::keptCommands() const {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  for (const auto& [robot, sent] : commands_) n += sent.size();
  return n;
}

std::size_t DdsBridge::keptSenseRequests() const {
  std::lock_guard lock(mutex_);
  return sense_requests_.size();
}

std::int64_t DdsBridge::readerRenewals() const {
  std::int64_t n = detections_reader_->renewals() + result_reader_->renewals();
  if (state_reader_) n += state_reader_->renewals() + status_reader_->renewals();
  return n;
}

std::size_t DdsBridge::stateInstances() const {
  if (state_reader_) return state_reader_->instances();
  std::lock_guard lock(mutex_);
  return robots_.size();
}

std::vector<RobotInfo> DdsBridge::robotInfo() const {
  std::lock_guard lock(mutex_);
  const auto now = execution::Clock::now();
  std::vector<RobotInfo> out;
  for (const auto& [name, r] : robots_) {
    RobotInfo info = r.info;
    info.age = seconds(now - r.arrived);
    info.live = info.age <= live_timeout_;
    out.push_back(std::move(info));
  }
  return out;
}

std::vector<ObjectInfo> DdsBridge::objectInfo() const {
  std::lock_guard lock(mutex_);
  const auto now = execution::Clock::now();
  std::vector<ObjectInfo> out;
  for (const auto& [name, o] : objects_) {
    ObjectInfo info = o.info;
    info.age = seconds(now - o.seen);
    out.push_back(std::move(info));
  }
  return out;
}

bool DdsBridge::waitForDrivers(int count, std::chrono::milliseconds timeout) const {
  if (profile_ == DdsProfile::kKvp)
    return trajectory_->waitForMatch(count, timeout) && gripper_->waitForMatch(count, timeout);
  const auto until = execution::Clock::now() + timeout;
  while (true) {
    int reachable = 0;
    {
      std::lock_guard lock(ros2_mutex_);
      for (const auto& [name, client] : ros2_robots_)
        reachable += client->waitForController(std::chrono::milliseconds(0));
    }
    if (reachable >= count) return true;
    if (execution::Clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool DdsBridge::waitForVision(int count, std::chrono::milliseconds timeout) const {
  return sense_request_.waitForMatch(count, timeout);
}

std::vector<std::int64_t> DdsBridge::stateLatencies() const {
  std::lock_guard lock(mutex_);
  return latencies_;
}

}  // namespace kvp::server
