// `kvp vision detect|render` (docs/vision.md): bottles in one RGB-D frame,
// and RGB-D frames rendered from a scene's camera. JSON on standard output;
// errors on standard error with exit code 2.

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/command.h"
#include "cli/scene_camera.h"
#include "cli/scene_plan.h"
#include "core/error.h"
#include "vision/detect.h"
#include "vision/frame.h"

namespace kvp::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

// Millimetre precision is what the camera gives: positions to 0.1 mm.
double rounded(double v, double unit = 1e-4) { return std::round(v / unit) * unit; }
ordered_json vec(const vision::Vec3& p) { return {rounded(p.x()), rounded(p.y()), rounded(p.z())}; }

ordered_json detectionsJson(const vision::DetectResult& r, const vision::VisionConfig& config, bool associated) {
  ordered_json detections = ordered_json::array();
  for (const vision::Detection& d : r.detections) {
    ordered_json j = {{"position", vec(d.position)},
                      {"type", config.object_type},
                      {"attributes", {{"content", d.content()}}},
                      {"confidence", rounded(d.confidence, 1e-3)},
                      {"liquid_fraction", rounded(d.liquid_fraction, 1e-3)},
                      {"height", rounded(d.height)},
                      {"radius", rounded(d.radius)},
                      {"pixels", d.pixels},
                      {"partial", d.partial}};
    if (associated) j["object"] = d.object.empty() ? ordered_json(nullptr) : ordered_json(d.object);
    detections.push_back(j);
  }
  ordered_json clutter = ordered_json::array();
  for (const vision::Clutter& c : r.clutter)
    clutter.push_back({{"position", vec(c.position)},
                       {"height", rounded(c.height)},
                       {"radius", rounded(c.radius)},
                       {"pixels", c.pixels},
                       {"why", c.why}});
  ordered_json stages = ordered_json::object();
  for (const auto& [name, ms] : r.stages) stages[name] = rounded(ms, 1e-3);
  return {{"detections", detections},
          {"clutter", clutter},
          {"surface_z", rounded(r.surface_z)},
          {"depth_pixels", r.depth_pixels},
          {"stages_ms", stages}};
}

void printText(const vision::DetectResult& r) {
  std::cout << std::fixed << std::setprecision(3) << "surface at z = " << r.surface_z << " m; " << r.detections.size()
            << " bottle(s), " << r.clutter.size() << " other object(s)\n";
  for (const vision::Detection& d : r.detections) {
    std::cout << "  bottle at (" << d.position.x() << ", " << d.position.y() << ", " << d.position.z() << ") "
              << d.content() << " (liquid " << std::setprecision(2) << d.liquid_fraction << ", confidence "
              << d.confidence << std::setprecision(3) << "), height " << d.height << " m, radius " << d.radius << " m"
              << (d.partial ? ", partly seen" : "") << (d.object.empty() ? "" : ": " + d.object) << "\n";
  }
  for (const vision::Clutter& c : r.clutter)
    std::cout << "  not a bottle at (" << c.position.x() << ", " << c.position.y() << "): " << c.why << "\n";
  std::cout << std::setprecision(2) << "stages:";
  for (const auto& [name, ms] : r.stages) std::cout << " " << name << " " << ms << " ms;";
  std::cout << "\n";
}

struct DetectOptions {
  std::string camera, rgb, depth, config, scene, format = "json", debug_dir;
};

int runDetect(const DetectOptions& o) {
  const vision::Camera camera = vision::Camera::fromFile(o.camera);
  const vision::VisionConfig config =
      o.config.empty() ? vision::VisionConfig{} : vision::VisionConfig::fromFile(o.config);
  const vision::Frame frame = vision::readFrame(o.rgb, o.depth);
  vision::DetectResult r = vision::detect(frame, camera, config);
  if (!o.scene.empty()) {
    const Scene scene = Scene::fromFile(o.scene, SceneOptions::withoutRobots());
    vision::associate(r.detections, knownObjects(scene, config.object_type), config);
  }
  if (!o.debug_dir.empty()) {
    fs::create_directories(o.debug_dir);
    vision::writeMask(r.above_mask, (fs::path(o.debug_dir) / "above.png").string());
    vision::writeMask(r.bottle_mask, (fs::path(o.debug_dir) / "bottles.png").string());
    vision::writeMask(r.liquid_mask, (fs::path(o.debug_dir) / "liquid.png").string());
  }
  if (o.format == "text")
    printText(r);
  else
    std::cout << detectionsJson(r, config, !o.scene.empty()).dump(2) << "\n";
  return kExitOk;
}

struct RenderCliOptions {
  std::string scene, sensor, truth, out;
  SceneRenderOptions render;
  bool no_tints = false;
};

int runRender(RenderCliOptions o) {
  auto scene = std::make_shared<const Scene>(Scene::fromFile(o.scene));
  if (!o.truth.empty()) o.render.empty = readEmptyTruth(o.truth, *scene, o.render.fluent);
  for (const std::string& h : o.render.hidden)
    if (scene->findObject(h) < 0)
      throw ValidationError("--hide: no object '" + h + "' in scene '" + scene->name() + "'");
  o.render.varied_tints = !o.no_tints;
  SessionOptions so;
  so.cache_folder = defaultCacheFolder();
  if (!so.cache_folder.empty()) fs::create_directories(so.cache_folder);
  const auto session = Session::create(scene, so);
  const RenderedScene r = renderScene(*session, o.sensor, o.render);
  fs::create_directories(o.out);
  const fs::path dir(o.out);
  vision::writeFrame(r.frame, (dir / "rgb.png").string(), (dir / "depth.png").string());
  auto write = [](const fs::path& path, const std::string& text) {
    std::ofstream f(path);
    f << text;
    if (!f) throw IoError("cannot write '" + path.string() + "'");
  };
  write(dir / "camera.json", r.camera.toJson());
  ordered_json objects = ordered_json::array();
  for (const RenderedObject& obj : r.objects) {
    ordered_json j = {{"name", obj.name}, {"position", vec(obj.position)}, {"bottle", obj.bottle}};
    if (obj.bottle) {
      j["content"] = obj.empty ? "empty" : "full";
      j["fill"] = rounded(obj.fill, 1e-3);
      j["tint"] = obj.tint;
    } else if (!obj.shape.empty()) {
      j["shape"] = obj.shape;
    }
    objects.push_back(j);
  }
  write(dir / "truth.json", ordered_json{{"scene", scene->name()}, {"objects", objects}}.dump(2) + "\n");
  std::cout << "kvp vision render: " << dir / "rgb.png"
            << ", " << dir / "depth.png"
            << ", " << dir / "camera.json"
            << ", " << dir / "truth.json"
            << " (" << r.camera.width << "x" << r.camera.height << ", " << r.objects.size() << " objects)\n";
  return kExitOk;
}

void addVisionCommands(CLI::App& app, int& exit_code) {
  CLI::App* vision = app.add_subcommand("vision", "Perception: bottles in RGB-D frames, frames rendered from scenes");
  vision->require_subcommand(1);

  auto d = std::make_shared<DetectOptions>();
  CLI::App* detect = vision->add_subcommand("detect", "Find bottles in one RGB-D frame and tell full from empty");
  detect->add_option("--camera", d->camera, "camera file (JSON: intrinsics and pose)")->required();
  detect->add_option("--rgb", d->rgb, "colour image (PNG or JPEG)")->required();
  detect->add_option("--depth", d->depth, "depth image (16-bit PNG)")->required();
  detect->add_option("--config", d->config, "vision configuration (JSON; default: the built-in one)");
  detect->add_option("--scene", d->scene, "scene file: match detections to its objects");
  detect->add_option("--format", d->format, "text or json")->check(CLI::IsMember({"text", "json"}));
  detect->add_option("--debug-dir", d->debug_dir, "write the masks used (above.png, bottles.png, liquid.png)");
  detect->callback([d, &exit_code] { exit_code = runDetect(*d); });

  auto r = std::make_shared<RenderCliOptions>();
  CLI::App* render = vision->add_subcommand("render", "Render an RGB-D frame of a scene from one of its cameras");
  render->add_option("--scene", r->scene, "scene file")->required();
  render->add_option("--sensor", r->sensor, "sensor name (default: the scene's first)");
  render->add_option("--truth", r->truth, "truth file: {\"isEmptyBottle\": {\"bottle0\": true, ...}}");
  render->add_option("--out", r->out, "folder for rgb.png, depth.png, camera.json, truth.json")->required();
  render->add_option("--seed", r->render.seed, "noise, tints, fill levels and clutter");
  render->add_option("--clutter", r->render.clutter, "this many objects that are not bottles")
      ->check(CLI::Range(0, 50));
  render->add_option("--depth-noise", r->render.render.depth_noise, "depth noise, m (standard deviation)")
      ->check(CLI::Range(0.0, 0.05));
  render->add_option("--holes", r->render.render.hole_fraction, "fraction of pixels without depth")
      ->check(CLI::Range(0.0, 0.5));
  render->add_flag("--no-tints", r->no_tints, "all glass clear");
  render->add_option("--hide", r->render.hidden, "an object not drawn (repeatable)");
  render->callback([r, &exit_code] { exit_code = runRender(*r); });
}

Registrar registrar{"vision", &addVisionCommands};

}  // namespace
}  // namespace kvp::cli
