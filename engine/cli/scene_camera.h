#pragma once
// A scene seen by its cameras: what `kvp vision`, the kvp-vision node and
// the vision tests share (docs/vision.md).
//  - sceneCamera: a scene sensor as a vision::Camera;
//  - renderScene: an RGB-D frame of the scene from one of its sensors, the
//    bottles full or empty as a truth says, in glass of varied tints, with
//    clutter that is not a bottle if asked;
//  - knownObjects: the scene's objects as what detections are matched to.
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "kvp/scene.h"
#include "kvp/session.h"
#include "vision/camera.h"
#include "vision/detect.h"
#include "vision/render.h"

namespace kvp::cli {

// The camera of sensor `name` ("" for the scene's first): its intrinsics, or
// 640 x 480 from its field of view. @throws kvp::NotFoundError naming the
// sensors there are.
vision::Camera sceneCamera(const Scene& scene, const std::string& name);

// Which bottles are empty: a truth file {"<fluent>": {"<object>": true|false}}
// (the fake vision's format), e.g. {"isEmptyBottle": {"bottle0": true}}; only
// `fluent` is read. @throws kvp::NotFoundError, kvp::ParseError,
// kvp::ValidationError (an object the scene does not have, a value not a boolean).
std::map<std::string, bool> readEmptyTruth(const std::string& path, const Scene& scene, const std::string& fluent);

struct SceneRenderOptions {
  vision::RenderOptions render;
  // object -> empty. A bottle not named here is empty if the scene knows it
  // is (its `fluent` attribute), else full.
  std::map<std::string, bool> empty;
  std::string fluent = "isEmptyBottle";
  std::string bottle_type = "bottle";     // the object type that holds liquid
  double fill_min = 0.5, fill_max = 0.9;  // a full bottle's fill, of its height (drawn per bottle)
  bool varied_tints = true;               // glass clear, green, blue or smoke; else all clear
  int clutter = 0;                        // boxes and cans (not bottles) placed free of the scene's places
  std::set<std::string> hidden;           // objects not drawn (out of the camera's sight)
  std::uint64_t seed = 1;
};

// What a rendered frame shows, for scoring a detector.
struct RenderedObject {
  std::string name;                              // a scene object, or "clutter<k>"
  vision::Vec3 position = vision::Vec3::Zero();  // its axis on the surface
  bool bottle = false;
  bool empty = false;  // bottles
  double fill = 0;     // bottles: of the height
  std::string tint;    // bottles
  std::string shape;   // clutter: "can", "box", "post"
};

struct RenderedScene {
  vision::Frame frame;
  vision::Camera camera;
  std::vector<RenderedObject> objects;
  // The bodies drawn (scene volumes, then clutter), for tests that add their own.
  std::vector<vision::RenderBody> bodies;
};

// @throws kvp::NotFoundError (no such sensor).
RenderedScene renderScene(const Session& session, const std::string& sensor, const SceneRenderOptions& options);

// The scene's objects of `type` ("" for all) with their axis positions.
std::vector<vision::KnownObject> knownObjects(const Scene& scene, const std::string& type = {});

}  // namespace kvp::cli
