#pragma once
// RobotPort and VisionPort over the KVP DDS topics (kvp_dds): the executor's
// view of robots and vision on one DDS domain. Received samples are
// validated (dds/validate.h) and dropped with a count when malformed.
// This is the shape of the server's DDS bridge; the e2e tests use it to run
// the Executor against the fake robot and fake vision processes.

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "dds/dds.h"
#include "execution/ports.h"

namespace kvp::e2e {

class DdsPorts : public execution::RobotPort, public execution::VisionPort {
 public:
  // @throws kvp::ValidationError (domain id), kvp::dds::DdsError.
  explicit DdsPorts(int domain_id);

  // RobotPort
  std::vector<std::string> robots() const override;
  std::optional<execution::RobotState> state(const std::string& robot) const override;
  void sendTrajectory(const execution::TrajectoryCommand& command) override;
  void sendGripper(const execution::GripperCommand& command) override;
  std::optional<execution::CommandStatus> status(const std::string& robot,
                                                 const std::string& command_id) const override;
  // VisionPort
  std::optional<execution::SensedValue> attribute(const std::string& object, const std::string& name) const override;
  std::vector<std::string> objects() const override;
  void requestSense(const std::string& request_id, const std::string& fluent) override;
  std::optional<execution::SensedValue> senseResult(const std::string& request_id) const override;

  // Waits until the command writers have `count` matched readers.
  bool waitForDrivers(int count, std::chrono::milliseconds timeout) const;
  // Waits until the sense request writer has `count` matched readers.
  bool waitForVision(int count, std::chrono::milliseconds timeout) const;
  std::int64_t invalidSamples() const { return invalid_.load(); }
  // Stamp-to-arrival latency of state samples (ns, system clock), in arrival order.
  std::vector<std::int64_t> stateLatencies() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, execution::RobotState> states_;
  std::map<std::pair<std::string, std::string>, execution::CommandStatus> statuses_;
  std::map<std::string, std::map<std::string, execution::SensedValue>> attributes_;
  std::set<std::string> objects_;
  std::map<std::string, execution::SensedValue> results_;
  std::vector<std::int64_t> latencies_;
  std::atomic<std::int64_t> invalid_{0};

  dds::Participant participant_;
  dds::Writer<dds::JointTrajectory> trajectory_;
  dds::Writer<dds::GripperCommand> gripper_;
  dds::Writer<dds::SenseRequest> sense_request_;
  std::unique_ptr<dds::Reader<dds::JointState>> state_reader_;
  std::unique_ptr<dds::Reader<dds::CommandStatus>> status_reader_;
  std::unique_ptr<dds::Reader<dds::Detections>> detections_reader_;
  std::unique_ptr<dds::Reader<dds::SenseResult>> result_reader_;
};

}  // namespace kvp::e2e
