#pragma once
// libkvpdriver: what a robot controller or a vision node links to talk to
// kvp-server over DDS (topics and QoS: docs/dds.md). A Driver subscribes to
// trajectories, gripper commands and sense requests (typed callbacks, only
// for the callbacks given) and publishes joint states, command statuses,
// detections and sense results.
//
// Received samples are validated first (dds/validate.h): a malformed
// trajectory or gripper command for one of this driver's robots is answered
// with a REJECTED CommandStatus carrying the reason, and never reaches the
// callback. Callbacks run on Fast DDS threads and must return quickly.

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dds/types.h"

namespace kvp::driver {

struct DriverCallbacks {
  // A valid trajectory for one of the robots; zero points means stop now.
  std::function<void(const dds::JointTrajectory&)> on_trajectory;
  std::function<void(const dds::GripperCommand&)> on_gripper;
  // Answers a sense request, or nullopt to leave it to another node; the
  // answer is published on kvp/sense/result with the request's id.
  std::function<std::optional<dds::SenseResult>(const dds::SenseRequest&)> on_sense_request;
  // A sample that failed validation (default: a line on stderr).
  std::function<void(const std::string& message)> on_invalid;
};

struct DriverOptions {
  int domain_id = 0;                // [0, 232]
  std::string name = "kvp-driver";  // the DDS participant name
  // The robots this driver controls; commands for others are ignored.
  // Empty: every robot.
  std::vector<std::string> robots;
};

class Driver {
 public:
  // @throws kvp::ValidationError (domain id), kvp::dds::DdsError.
  Driver(const DriverOptions& options, DriverCallbacks callbacks);
  ~Driver();
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

  // Each publish validates the sample (kvp::ValidationError) and stamps it
  // with dds::nowNs() when stamp_ns is 0. Thread-safe.
  void publishState(dds::JointState state);
  void publishStatus(dds::CommandStatus status);
  void publishDetections(dds::Detections detections);
  void reportStatus(const std::string& robot, const std::string& command_id, dds::CommandState state,
                    double progress = 0.0, const std::string& message = "");

  // True once `count` subscribers of kvp/robot/state are matched (a server).
  bool waitForStateSubscribers(int count, std::chrono::milliseconds timeout) const;
  // True once `count` publishers of kvp/robot/trajectory are matched.
  bool waitForTrajectoryPublishers(int count, std::chrono::milliseconds timeout) const;

  bool controls(const std::string& robot) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace kvp::driver
