#include "dds/validate.h"

#include <cmath>
#include <set>
#include <sstream>

#include "core/error.h"

namespace kvp::dds {

namespace {

[[noreturn]] void fail(const std::string& what, const std::string& message) {
  throw ValidationError(what + ": " + message);
}

void checkNames(const std::string& what, const std::vector<std::string>& names) {
  if (names.empty()) fail(what, "names: empty");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) fail(what, "names[" + std::to_string(i) + "]: empty");
    if (!seen.insert(names[i]).second) fail(what, "names[" + std::to_string(i) + "]: '" + names[i] + "' twice");
  }
}

void checkValues(const std::string& what, const std::string& field, const std::vector<double>& values, std::size_t n,
                 bool may_be_empty) {
  if (values.empty() && may_be_empty) return;
  if (values.size() != n)
    fail(what, field + ": " + std::to_string(values.size()) + " values for " + std::to_string(n) + " joints");
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i])) fail(what, field + "[" + std::to_string(i) + "]: not finite");
}

std::string number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace

void validate(const JointState& s) {
  const std::string what = "JointState " + (s.robot.empty() ? std::string("(no robot)") : s.robot);
  if (s.robot.empty()) fail(what, "robot: empty");
  checkNames(what, s.names);
  checkValues(what, "positions", s.positions, s.names.size(), false);
  checkValues(what, "velocities", s.velocities, s.names.size(), true);
}

void validate(const JointTrajectory& t) {
  const std::string what = "JointTrajectory " + t.robot + "/" + t.command_id;
  if (t.robot.empty()) fail(what, "robot: empty");
  if (t.command_id.empty()) fail(what, "command_id: empty");
  if (t.points.empty()) return;  // stop
  checkNames(what, t.names);
  double previous = -1.0;
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const TrajectoryPoint& p = t.points[i];
    const std::string at = "points[" + std::to_string(i) + "]";
    checkValues(what, at + ".positions", p.positions, t.names.size(), false);
    checkValues(what, at + ".velocities", p.velocities, t.names.size(), true);
    checkValues(what, at + ".accelerations", p.accelerations, t.names.size(), true);
    if (!std::isfinite(p.time_from_start) || p.time_from_start < 0.0)
      fail(what, at + ".time_from_start: " + number(p.time_from_start) + " (must be finite and >= 0)");
    if (p.time_from_start <= previous)
      fail(what, at + ".time_from_start: " + number(p.time_from_start) + " does not follow " + number(previous));
    previous = p.time_from_start;
  }
}

void validate(const GripperCommand& c) {
  const std::string what = "GripperCommand " + c.robot + "/" + c.command_id;
  if (c.robot.empty()) fail(what, "robot: empty");
  if (c.command_id.empty()) fail(what, "command_id: empty");
}

void validate(const CommandStatus& s) {
  const std::string what = "CommandStatus " + s.robot + "/" + s.command_id;
  if (s.robot.empty()) fail(what, "robot: empty");
  if (s.command_id.empty()) fail(what, "command_id: empty");
  if (!std::isfinite(s.progress)) fail(what, "progress: not finite");
}

void validate(const Detections& d) {
  const std::string what = "Detections " + (d.sensor.empty() ? std::string("(no sensor)") : d.sensor);
  if (d.sensor.empty()) fail(what, "sensor: empty");
  for (std::size_t i = 0; i < d.objects.size(); ++i) {
    const Detection& o = d.objects[i];
    const std::string at = "objects[" + std::to_string(i) + "]";
    if (o.object.empty()) fail(what, at + ".object: empty");
    const Pose& p = o.pose;
    for (double v : {p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw})
      if (!std::isfinite(v)) fail(what, at + ".pose: not finite");
    const double norm = std::sqrt(p.qx * p.qx + p.qy * p.qy + p.qz * p.qz + p.qw * p.qw);
    if (std::abs(norm - 1.0) > 1e-3) fail(what, at + ".pose: quaternion norm " + number(norm) + ", expected 1");
    if (!(o.confidence >= 0.0 && o.confidence <= 1.0))
      fail(what, at + ".confidence: " + number(o.confidence) + " outside [0, 1]");
    for (std::size_t j = 0; j < o.attributes.size(); ++j)
      if (o.attributes[j].name.empty()) fail(what, at + ".attributes[" + std::to_string(j) + "].name: empty");
  }
}

void validate(const SenseRequest& r) {
  const std::string what = "SenseRequest " + r.request_id;
  if (r.request_id.empty()) fail(what, "request_id: empty");
  if (r.fluent.empty()) fail(what, "fluent: empty");
}

void validate(const SenseResult& r) {
  const std::string what = "SenseResult " + r.request_id;
  if (r.request_id.empty()) fail(what, "request_id: empty");
  if (r.fluent.empty()) fail(what, "fluent: empty");
  if (!(r.confidence >= 0.0 && r.confidence <= 1.0))
    fail(what, "confidence: " + number(r.confidence) + " outside [0, 1]");
}

}  // namespace kvp::dds
