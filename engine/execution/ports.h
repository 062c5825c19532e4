#pragma once
// What the executor needs from the world, as interfaces (design.md: the
// engine builds and tests without DDS; server/ implements these over DDS,
// tests implement them in memory).
//
// Units: radians (metres for prismatic joints), rad/s, rad/s², seconds.
// Every method may be called from the executor's thread while the port's
// own threads deliver samples: implementations synchronise internally.
// Port methods do not throw for "not there yet": they return nullopt.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "motion/trajectory.h"

namespace kvp::execution {

using Clock = std::chrono::steady_clock;

// The latest joint state of one robot, with its arrival time (staleness is
// judged from arrival, not from the sender's stamp).
struct RobotState {
  std::vector<std::string> names;
  std::vector<double> positions;
  Clock::time_point received;
};

// A trajectory for the named joints of one robot; points are timed from the
// robot's receipt (time_from_start, seconds). No points: stop now.
struct TrajectoryCommand {
  std::string robot;
  std::string command_id;
  std::vector<std::string> names;
  std::vector<motion::TrajectorySample> points;  // time = time_from_start
};

struct GripperCommand {
  std::string robot;
  std::string command_id;
  bool close = false;
};

enum class CommandState { kAccepted, kExecuting, kSucceeded, kFailed, kRejected };
const char* toString(CommandState state);

struct CommandStatus {
  CommandState state = CommandState::kAccepted;
  double progress = 0.0;
  std::string message;
};

class RobotPort {
 public:
  virtual ~RobotPort() = default;
  // Robots whose state has been seen (they are all stopped on a failure).
  virtual std::vector<std::string> robots() const = 0;
  virtual std::optional<RobotState> state(const std::string& robot) const = 0;
  virtual void sendTrajectory(const TrajectoryCommand& command) = 0;
  virtual void sendGripper(const GripperCommand& command) = 0;
  // The latest status the robot reported for a command, if any.
  virtual std::optional<CommandStatus> status(const std::string& robot, const std::string& command_id) const = 0;
};

// A sensed value of a fluent: "true"/"false" for a Kw formula, a constant
// for a Kv term.
struct SensedValue {
  std::string value;
  double confidence = 1.0;  // 0..1
};

class VisionPort {
 public:
  virtual ~VisionPort() = default;
  // The latest detected attribute `name` of `object` (e.g. isEmptyBottle of
  // bottle0), if a detection carried it.
  virtual std::optional<SensedValue> attribute(const std::string& object, const std::string& name) const = 0;
  // Every object name vision has reported so far.
  virtual std::vector<std::string> objects() const = 0;
  // Asks vision to sense `fluent` ("isEmptyBottle(bottle0)").
  virtual void requestSense(const std::string& request_id, const std::string& fluent) = 0;
  virtual std::optional<SensedValue> senseResult(const std::string& request_id) const = 0;
};

}  // namespace kvp::execution
