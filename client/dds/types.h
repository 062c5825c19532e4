#pragma once
// The samples of the KVP DDS contract (api/kvp.idl) as plain C++ values.
// kvp_dds converts them to and from the fastddsgen types, so code that uses
// them never sees Fast DDS (and the generated `kvp::Pose` never meets the
// engine's `kvp::Pose`).
//
// Units: radians (metres for prismatic joints), rad/s, rad/s², seconds;
// poses in the world frame (metres; unit quaternion x y z w); stamps in
// nanoseconds since the Unix epoch (nowNs()).

#include <cstdint>
#include <string>
#include <vector>

namespace kvp::dds {

struct JointState {
  std::string robot;  // key
  std::vector<std::string> names;
  std::vector<double> positions;
  std::vector<double> velocities;  // empty or one per name
  std::uint64_t stamp_ns = 0;
};

struct TrajectoryPoint {
  std::vector<double> positions, velocities, accelerations;  // one per name (velocities, accelerations may be empty)
  double time_from_start = 0.0;                              // s
};

// Zero points: stop now.
struct JointTrajectory {
  std::string robot;  // key
  std::string command_id;
  std::vector<std::string> names;
  std::vector<TrajectoryPoint> points;
};

struct GripperCommand {
  std::string robot;  // key
  std::string command_id;
  bool close = false;
};

enum class CommandState { kAccepted, kExecuting, kSucceeded, kFailed, kRejected };
// "ACCEPTED", ... as in the IDL.
const char* toString(CommandState state);

struct CommandStatus {
  std::string robot;  // key
  std::string command_id;
  CommandState state = CommandState::kAccepted;
  double progress = 0.0;  // 0..1
  std::string message;
  std::uint64_t stamp_ns = 0;
};

struct Pose {
  double x = 0, y = 0, z = 0;
  double qx = 0, qy = 0, qz = 0, qw = 1;
};

struct Attribute {
  std::string name, value;
};

struct Detection {
  std::string object;
  std::string type;
  Pose pose;
  std::vector<Attribute> attributes;
  double confidence = 1.0;  // 0..1
};

struct Detections {
  std::string sensor;  // key
  std::vector<Detection> objects;
  std::uint64_t stamp_ns = 0;
};

struct SenseRequest {
  std::string request_id;
  std::string fluent;  // e.g. "isEmptyBottle(bottle0)"
};

struct SenseResult {
  std::string request_id;
  std::string fluent;
  std::string value;  // "true" / "false", or a function value
  double confidence = 1.0;
};

// Nanoseconds since the Unix epoch (system clock), for stamp_ns.
std::uint64_t nowNs();

}  // namespace kvp::dds
