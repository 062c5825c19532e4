#pragma once
// How one vision detection changes kvp-server's scene (docs/dds.md). A pure
// function of the scene and the detection, so the rules are tested without
// DDS; server/routes_execution.cpp applies its result on the detection
// thread.
//
// - An attribute "true"/"false" of a known object becomes knowledge when its
//   name is isEmptyBottle or an attribute some object of the scene already
//   has.
// - An object the scene does not know is added, if its name is a planning
//   name, its type a scene object type and its pose finite with a unit
//   quaternion; otherwise the object is refused for good.
// - A known object detected more than kMoveTolerance (position) or
//   kTurnTolerance (rotation) from its scene pose is moved there (its
//   location becomes the one within Scene::kAtTolerance, or none). Not an
//   object in `held` (one the running execution holds or is picking up or
//   putting down: its pose is the plan's business), and not onto a location
//   another object takes (the pose is refused; attributes still apply) —
//   in the scene, or in `plan_places`, where the running execution has put
//   an object the scene does not show there yet. A new object onto such a
//   place is refused too, but not for good (the plan may take that one
//   away).
//   Within the tolerances nothing changes, so detection noise does not make
//   a new scene snapshot (and drop cached extern answers) ten times a second.

#include <map>
#include <optional>
#include <set>
#include <string>

#include "kvp/scene.h"
#include "server/dds_bridge.h"

namespace kvp::server {

constexpr double kMoveTolerance = 0.005;   // m: 5 mm
constexpr double kTurnTolerance = 0.0175;  // rad: about 1 degree

struct DetectionEdit {
  std::optional<Scene> scene;  // the scene with the detection applied; nullopt: no change
  std::string change;          // what changed, for the log and the trace ("" if nothing)
  bool added = false;          // a new object
  bool moved = false;          // a known object's pose changed
  std::string location;        // where a moved object now stands ("" for no named location)
  std::string refused;         // why (part of) the detection was not applied ("" if nothing was refused)
  bool refuse_object = false;  // an unknown object that cannot be added: ignore it from now on
};

// @pre `detection.object` is not empty. Never throws for a bad detection:
// the reason is in `refused`.
// `plan_places`: location -> object (Executions::planPlaces()).
DetectionEdit editForDetection(const Scene& scene, const ObjectInfo& detection, const std::set<std::string>& held,
                               const std::map<std::string, std::string>& plan_places = {});

// A detection's pose as a scene pose (metres, world frame); nullopt if it is
// not finite or its quaternion is not (within 1e-3) a unit one.
std::optional<Pose> scenePose(const dds::Pose& pose);

}  // namespace kvp::server
