#include "dds_ports.h"

#include "core/error.h"
#include "dds/validate.h"

namespace kvp::e2e {

namespace {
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
}  // namespace

DdsPorts::DdsPorts(int domain_id)
    : participant_(domain_id, "kvp-e2e"),
      trajectory_(participant_),
      gripper_(participant_),
      sense_request_(participant_) {
  state_reader_ = std::make_unique<dds::Reader<dds::JointState>>(participant_, [this](const dds::JointState& s) {
    const auto arrived = execution::Clock::now();
    const std::uint64_t now_ns = dds::nowNs();
    try {
      dds::validate(s);
    } catch (const ValidationError&) {
      ++invalid_;
      return;
    }
    std::lock_guard lock(mutex_);
    states_[s.robot] = {s.names, s.positions, arrived};
    if (latencies_.size() < 100000) latencies_.push_back(static_cast<std::int64_t>(now_ns - s.stamp_ns));
  });
  status_reader_ = std::make_unique<dds::Reader<dds::CommandStatus>>(participant_, [this](const dds::CommandStatus& s) {
    try {
      dds::validate(s);
    } catch (const ValidationError&) {
      ++invalid_;
      return;
    }
    std::lock_guard lock(mutex_);
    auto [it, fresh] = statuses_.try_emplace({s.robot, s.command_id});
    execution::CommandStatus& out = it->second;
    // A terminal state is never overwritten (by a late EXECUTING, or by a
    // second answer to the same command id).
    const bool terminal = out.state == execution::CommandState::kSucceeded ||
                          out.state == execution::CommandState::kFailed ||
                          out.state == execution::CommandState::kRejected;
    if (!fresh && terminal) return;
    out = {toExecution(s.state), s.progress, s.message};
  });
  detections_reader_ = std::make_unique<dds::Reader<dds::Detections>>(participant_, [this](const dds::Detections& d) {
    try {
      dds::validate(d);
    } catch (const ValidationError&) {
      ++invalid_;
      return;
    }
    std::lock_guard lock(mutex_);
    for (const dds::Detection& o : d.objects) {
      objects_.insert(o.object);
      for (const dds::Attribute& a : o.attributes) attributes_[o.object][a.name] = {a.value, o.confidence};
    }
  });
  result_reader_ = std::make_unique<dds::Reader<dds::SenseResult>>(participant_, [this](const dds::SenseResult& r) {
    try {
      dds::validate(r);
    } catch (const ValidationError&) {
      ++invalid_;
      return;
    }
    std::lock_guard lock(mutex_);
    results_[r.request_id] = {r.value, r.confidence};
  });
}

std::vector<std::string> DdsPorts::robots() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [name, s] : states_) out.push_back(name);
  return out;
}

std::optional<execution::RobotState> DdsPorts::state(const std::string& robot) const {
  std::lock_guard lock(mutex_);
  auto it = states_.find(robot);
  if (it == states_.end()) return std::nullopt;
  return it->second;
}

void DdsPorts::sendTrajectory(const execution::TrajectoryCommand& c) {
  dds::JointTrajectory t{c.robot, c.command_id, c.names, {}};
  for (const motion::TrajectorySample& p : c.points) {
    dds::TrajectoryPoint out;
    out.positions.assign(p.position.data(), p.position.data() + p.position.size());
    out.velocities.assign(p.velocity.data(), p.velocity.data() + p.velocity.size());
    out.accelerations.assign(p.acceleration.data(), p.acceleration.data() + p.acceleration.size());
    out.time_from_start = p.time;
    t.points.push_back(std::move(out));
  }
  trajectory_.write(t);
}

void DdsPorts::sendGripper(const execution::GripperCommand& c) { gripper_.write({c.robot, c.command_id, c.close}); }

std::optional<execution::CommandStatus> DdsPorts::status(const std::string& robot, const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = statuses_.find({robot, id});
  if (it == statuses_.end()) return std::nullopt;
  return it->second;
}

std::optional<execution::SensedValue> DdsPorts::attribute(const std::string& object, const std::string& name) const {
  std::lock_guard lock(mutex_);
  auto o = attributes_.find(object);
  if (o == attributes_.end()) return std::nullopt;
  auto a = o->second.find(name);
  if (a == o->second.end()) return std::nullopt;
  return a->second;
}

std::vector<std::string> DdsPorts::objects() const {
  std::lock_guard lock(mutex_);
  return {objects_.begin(), objects_.end()};
}

void DdsPorts::requestSense(const std::string& id, const std::string& fluent) { sense_request_.write({id, fluent}); }

std::optional<execution::SensedValue> DdsPorts::senseResult(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = results_.find(id);
  if (it == results_.end()) return std::nullopt;
  return it->second;
}

bool DdsPorts::waitForDrivers(int count, std::chrono::milliseconds timeout) const {
  return trajectory_.waitForMatch(count, timeout) && gripper_.waitForMatch(count, timeout);
}

bool DdsPorts::waitForVision(int count, std::chrono::milliseconds timeout) const {
  return sense_request_.waitForMatch(count, timeout);
}

std::vector<std::int64_t> DdsPorts::stateLatencies() const {
  std::lock_guard lock(mutex_);
  return latencies_;
}

}  // namespace kvp::e2e
