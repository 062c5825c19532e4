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

// A name as an error message shows it: at most 64 characters.
std::string shown(const std::string& name) { return name.size() <= 64 ? name : name.substr(0, 64) + "..."; }

void checkLength(const std::string& what, const std::string& field, const std::string& text, std::size_t max) {
  if (text.size() > max)
    fail(what, field + ": " + std::to_string(text.size()) + " characters (at most " + std::to_string(max) + ")");
}

// Non-empty and at most kMaxNameLength characters.
void checkName(const std::string& what, const std::string& field, const std::string& name) {
  if (name.empty()) fail(what, field + ": empty");
  checkLength(what, field, name, kMaxNameLength);
}

void checkNames(const std::string& what, const std::vector<std::string>& names) {
  if (names.empty()) fail(what, "names: empty");
  if (names.size() > kMaxJoints)
    fail(what, "names: " + std::to_string(names.size()) + " (at most " + std::to_string(kMaxJoints) + ")");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    checkName(what, "names[" + std::to_string(i) + "]", names[i]);
    if (!seen.insert(names[i]).second) fail(what, "names[" + std::to_string(i) + "]: '" + shown(names[i]) + "' twice");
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
  const std::string what = "JointState " + (s.robot.empty() ? std::string("(no robot)") : shown(s.robot));
  checkName(what, "robot", s.robot);
  checkNames(what, s.names);
  checkValues(what, "positions", s.positions, s.names.size(), false);
  checkValues(what, "velocities", s.velocities, s.names.size(), true);
}

void validate(const JointTrajectory& t) {
  const std::string what = "JointTrajectory " + shown(t.robot) + "/" + shown(t.command_id);
  checkName(what, "robot", t.robot);
  checkName(what, "command_id", t.command_id);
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
  const std::string what = "GripperCommand " + shown(c.robot) + "/" + shown(c.command_id);
  checkName(what, "robot", c.robot);
  checkName(what, "command_id", c.command_id);
}

void validate(const CommandStatus& s) {
  const std::string what = "CommandStatus " + shown(s.robot) + "/" + shown(s.command_id);
  checkName(what, "robot", s.robot);
  checkName(what, "command_id", s.command_id);
  if (!std::isfinite(s.progress)) fail(what, "progress: not finite");
  checkLength(what, "message", s.message, kMaxTextLength);
}

void validate(const Detections& d) {
  const std::string what = "Detections " + (d.sensor.empty() ? std::string("(no sensor)") : shown(d.sensor));
  checkName(what, "sensor", d.sensor);
  if (d.objects.size() > kMaxDetected)
    fail(what, "objects: " + std::to_string(d.objects.size()) + " (at most " + std::to_string(kMaxDetected) + ")");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < d.objects.size(); ++i) {
    const Detection& o = d.objects[i];
    const std::string at = "objects[" + std::to_string(i) + "]";
    checkName(what, at + ".object", o.object);
    if (!seen.insert(o.object).second) fail(what, at + ".object: '" + shown(o.object) + "' twice");
    checkLength(what, at + ".type", o.type, kMaxNameLength);
    const Pose& p = o.pose;
    for (double v : {p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw})
      if (!std::isfinite(v)) fail(what, at + ".pose: not finite");
    const double norm = std::sqrt(p.qx * p.qx + p.qy * p.qy + p.qz * p.qz + p.qw * p.qw);
    if (std::abs(norm - 1.0) > 1e-3) fail(what, at + ".pose: quaternion norm " + number(norm) + ", expected 1");
    if (!(o.confidence >= 0.0 && o.confidence <= 1.0))
      fail(what, at + ".confidence: " + number(o.confidence) + " outside [0, 1]");
    if (o.attributes.size() > kMaxAttributes)
      fail(what, at + ".attributes: " + std::to_string(o.attributes.size()) + " (at most " +
                     std::to_string(kMaxAttributes) + ")");
    for (std::size_t j = 0; j < o.attributes.size(); ++j) {
      const std::string a = at + ".attributes[" + std::to_string(j) + "]";
      checkName(what, a + ".name", o.attributes[j].name);
      checkLength(what, a + ".value", o.attributes[j].value, kMaxTextLength);
    }
  }
}

void validate(const SenseRequest& r) {
  const std::string what = "SenseRequest " + shown(r.request_id);
  checkName(what, "request_id", r.request_id);
  if (r.fluent.empty()) fail(what, "fluent: empty");
  checkLength(what, "fluent", r.fluent, kMaxTextLength);
}

void validate(const SenseResult& r) {
  const std::string what = "SenseResult " + shown(r.request_id);
  checkName(what, "request_id", r.request_id);
  if (r.fluent.empty()) fail(what, "fluent: empty");
  checkLength(what, "fluent", r.fluent, kMaxTextLength);
  checkLength(what, "value", r.value, kMaxTextLength);
  if (!(r.confidence >= 0.0 && r.confidence <= 1.0))
    fail(what, "confidence: " + number(r.confidence) + " outside [0, 1]");
}

}  // namespace kvp::dds
