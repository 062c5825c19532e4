#include "server/scene_detections.h"

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "kvp/scene_edit.h"

namespace kvp::server {

namespace {

constexpr const char* kEmptyBottle = "isEmptyBottle";
constexpr double kPi = 3.14159265358979323846;

// A planning name as scene files allow it: letters, digits, '_' and '-'.
bool isName(const std::string& s) {
  if (s.empty() || s.size() > 128 || !std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

// "moved 0.120 m, turned 0.0 deg, to [x, y, z] at left" (or "at no named location").
std::string describeMove(const Scene& scene, const Scene& moved, int index, double distance, double angle) {
  const SceneObject& o = moved.objects()[static_cast<std::size_t>(index)];
  const Vec3 p = o.pose.translation();
  char text[160];
  std::snprintf(text, sizeof text, "moved %.3f m, turned %.1f deg, to [%.3f, %.3f, %.3f]", distance,
                angle * 180.0 / kPi, p.x(), p.y(), p.z());
  std::string out = text;
  out +=
      o.location >= 0 ? " at " + scene.locations()[static_cast<std::size_t>(o.location)].name : " at no named location";
  return out;
}

// The location object `index` of `scene` stands at ("" for none).
std::string locationName(const Scene& scene, int index) {
  const int l = scene.objects()[static_cast<std::size_t>(index)].location;
  return l < 0 ? "" : scene.locations()[static_cast<std::size_t>(l)].name;
}

// Why object `index` of `scene` may not stand where it does: another object
// the running execution has put there; "" if nothing is in the way.
std::string planTakes(const Scene& scene, int index, const std::map<std::string, std::string>& plan_places) {
  const std::string l = locationName(scene, index);
  if (l.empty()) return "";
  auto it = plan_places.find(l);
  if (it == plan_places.end() || it->second == scene.objects()[static_cast<std::size_t>(index)].name) return "";
  return "location '" + l + "' is taken by '" + it->second + "' (put there by the running execution)";
}

}  // namespace

std::optional<Pose> scenePose(const dds::Pose& p) {
  const double v[7] = {p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw};
  for (double x : v) {
    if (!std::isfinite(x)) return std::nullopt;
  }
  const double norm = std::sqrt(p.qx * p.qx + p.qy * p.qy + p.qz * p.qz + p.qw * p.qw);
  if (std::abs(norm - 1.0) > 1e-3) return std::nullopt;
  Pose out = Pose::Identity();
  out.translation() = Vec3(p.x, p.y, p.z);
  out.linear() = Eigen::Quaterniond(p.qw, p.qx, p.qy, p.qz).normalized().toRotationMatrix();
  return out;
}

DetectionEdit editForDetection(const Scene& scene, const ObjectInfo& object, const std::set<std::string>& held,
                               const std::map<std::string, std::string>& plan_places) {
  DetectionEdit edit;
  const int index = scene.findObject(object.object);
  // Attributes that may become knowledge: true/false values of names the
  // scene already uses (or isEmptyBottle).
  std::set<std::string> known_names{kEmptyBottle};
  for (const auto& o : scene.objects()) {
    for (const auto& [a, v] : o.attributes) known_names.insert(a);
  }
  std::map<std::string, bool> seen;
  for (const auto& [a, v] : object.attributes) {
    if (!known_names.count(a) || (v != "true" && v != "false")) continue;
    seen[a] = v == "true";
  }
  const std::optional<Pose> pose = scenePose(object.pose);

  if (index < 0) {
    auto refuse = [&](const std::string& why) {
      edit.refused = why;
      edit.refuse_object = true;
      return edit;
    };
    if (!isName(object.object)) return refuse("'" + object.object + "' is not a planning name");
    if (scene.findObjectType(object.type) < 0) return refuse("unknown object type '" + object.type + "'");
    if (!pose) return refuse("its pose is not finite or its quaternion is not a unit one");
    ObjectSpec spec;
    spec.name = object.object;
    spec.type = object.type;
    spec.pose = *pose;
    spec.attributes = seen;
    try {
      edit.scene = withObject(scene, spec);
    } catch (const Error& e) {
      return refuse(e.message());
    }
    if (std::string why = planTakes(*edit.scene, edit.scene->findObject(object.object), plan_places); !why.empty()) {
      edit.scene.reset();
      edit.refused = why;  // not for good: the plan may take that object away
      return edit;
    }
    edit.added = true;
    edit.change = "added (type " + object.type + ")";
    return edit;
  }

  const SceneObject& current = scene.objects()[static_cast<std::size_t>(index)];
  ObjectChange change;
  std::map<std::string, bool> merged = current.attributes;
  for (const auto& [a, v] : seen) merged[a] = v;
  std::string attributes_changed;
  if (merged != current.attributes) {
    change.attributes = merged;
    for (const auto& [a, v] : seen)
      attributes_changed += (attributes_changed.empty() ? "" : ", ") + a + " = " + (v ? "true" : "false");
  }
  double distance = 0.0, angle = 0.0;
  if (!held.count(object.object)) {
    if (!pose) {
      edit.refused = "its pose is not finite or its quaternion is not a unit one";
    } else {
      distance = (pose->translation() - current.pose.translation()).norm();
      angle = Eigen::AngleAxisd(current.pose.linear().transpose() * pose->linear()).angle();
      if (distance > kMoveTolerance || angle > kTurnTolerance) change.pose = *pose;
    }
  }
  if (!change.pose && !change.attributes) return edit;
  try {
    edit.scene = withObjectChange(scene, object.object, change);
    if (change.pose)
      if (std::string why = planTakes(*edit.scene, index, plan_places); !why.empty())
        throw Error(ErrorCode::kConflict, why);
  } catch (const Error& e) {
    edit.scene.reset();
    if (!change.pose) {
      edit.refused = e.message();
      return edit;
    }
    // The new pose does not fit (a location another object takes, in the
    // scene or by the running plan): keep the attributes.
    edit.refused = "its new pose: " + e.message();
    change.pose.reset();
    if (!change.attributes) return edit;
    try {
      edit.scene = withObjectChange(scene, object.object, change);
    } catch (const Error& again) {
      edit.refused = again.message();
      return edit;
    }
  }
  edit.moved = change.pose.has_value();
  if (edit.moved) edit.location = locationName(*edit.scene, index);
  edit.change = attributes_changed;
  if (edit.moved) {
    edit.change += (edit.change.empty() ? "" : "; ") + describeMove(scene, *edit.scene, index, distance, angle);
  }
  return edit;
}

}  // namespace kvp::server
