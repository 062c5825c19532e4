#include "cli/scene_camera.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "core/error.h"
#include "core/json_reader.h"

namespace kvp::cli {

using vision::Rgb;
using vision::Vec3;

vision::Camera sceneCamera(const Scene& scene, const std::string& name) {
  const auto& sensors = scene.sensors();
  auto it = name.empty()
                ? sensors.begin()
                : std::find_if(sensors.begin(), sensors.end(), [&](const Sensor& s) { return s.name == name; });
  if (it == sensors.end()) {
    std::string there;
    for (const Sensor& s : sensors) there += (there.empty() ? "" : ", ") + s.name;
    throw NotFoundError("scene '" + scene.name() + "' has no sensor" + (name.empty() ? "" : " '" + name + "'") +
                        (there.empty() ? "" : " (sensors: " + there + ")"));
  }
  vision::Camera c = vision::Camera::fromFov(640, 480, it->fov_x, it->fov_y, it->pose);
  if (const auto& i = it->intrinsics) {
    c.width = i->width, c.height = i->height, c.fx = i->fx, c.fy = i->fy, c.cx = i->cx, c.cy = i->cy;
    c.depth_scale = i->depth_scale;
  }
  c.check(scene.file(), it->path + (it->intrinsics ? ".intrinsics" : ""));
  return c;
}

std::map<std::string, bool> readEmptyTruth(const std::string& path, const Scene& scene, const std::string& fluent) {
  const nlohmann::json root = parseJson(readInputFile(path, "truth"), path);
  const JsonReader r(path, "(document)");
  r.object(root, "");
  std::map<std::string, bool> out;
  const nlohmann::json* of = JsonReader::optional(root, fluent.c_str());
  if (!of) return out;
  r.object(*of, fluent);
  for (const auto& [object, value] : of->items()) {
    const std::string where = jsonPath(fluent, object);
    if (scene.findObject(object) < 0) r.fail(where, "no object '" + object + "' in scene '" + scene.name() + "'");
    out[object] = r.boolean(value, where);
  }
  return out;
}

namespace {

struct Tint {
  const char* name;
  Rgb colour;
};
constexpr Tint kTints[] = {
    {"clear", {205, 215, 220}}, {"green", {50, 140, 70}}, {"blue", {60, 110, 190}}, {"smoke", {105, 105, 112}}};
constexpr Rgb kLiquid{225, 120, 20};  // amber: inside VisionConfig's default liquid range through every tint
constexpr Rgb kCounter{120, 95, 85};
constexpr Rgb kArm{170, 175, 185};
constexpr Rgb kClutter[] = {{200, 40, 40}, {40, 60, 160}, {230, 230, 230}, {30, 30, 30}};

}  // namespace

RenderedScene renderScene(const Session& session, const std::string& sensor, const SceneRenderOptions& options) {
  const Scene& scene = session.scene();
  RenderedScene out;
  out.camera = sceneCamera(scene, sensor);
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const Session::SceneVolume& v : session.volumes()) {
    if (v.kind == Session::SceneVolume::Kind::kObject && options.hidden.count(v.name)) continue;
    vision::RenderBody body;
    body.volume = v.volume;
    if (v.kind == Session::SceneVolume::Kind::kObstacle) body.colour = kCounter;
    if (v.kind == Session::SceneVolume::Kind::kArm) body.colour = kArm;
    if (v.kind == Session::SceneVolume::Kind::kObject) {
      const SceneObject& o = scene.objects()[static_cast<std::size_t>(scene.findObject(v.name))];
      RenderedObject seen;
      seen.name = o.name;
      seen.position = o.pose.translation();
      seen.bottle = v.type == options.bottle_type;
      body.colour = kClutter[0];
      if (seen.bottle) {
        auto e = options.empty.find(o.name);
        auto known = o.attributes.find(options.fluent);
        seen.empty = e != options.empty.end() ? e->second : known != o.attributes.end() && known->second;
        const Tint& tint = options.varied_tints ? kTints[rng() % std::size(kTints)] : kTints[0];
        seen.tint = tint.name;
        body.colour = tint.colour;
        const double fill = options.fill_min + (options.fill_max - options.fill_min) * unit(rng);
        if (!seen.empty) {
          const geometry::Aabb box = v.volume.aabb();
          seen.fill = fill;
          body.liquid_top = box.min.z() + fill * (box.max.z() - box.min.z());
          body.liquid = kLiquid;
        }
      }
      out.objects.push_back(seen);
    }
    out.bodies.push_back(std::move(body));
  }

  // Clutter: within the places' box, 0.15 m from every place and object.
  if (options.clutter > 0 && !scene.locations().empty()) {
    geometry::Aabb area;
    for (const NamedLocation& l : scene.locations()) area.extend(l.pose.translation());
    area.min -= Vec3(0.1, 0.1, 0), area.max += Vec3(0.1, 0.1, 0);
    std::vector<Vec3> taken;
    for (const NamedLocation& l : scene.locations()) taken.push_back(l.pose.translation());
    for (const SceneObject& o : scene.objects()) taken.push_back(o.pose.translation());
    const double z = scene.locations().front().pose.translation().z();
    int placed = 0;
    for (int attempt = 0; attempt < 200 * options.clutter && placed < options.clutter; ++attempt) {
      const Vec3 at(area.min.x() + unit(rng) * (area.max.x() - area.min.x()),
                    area.min.y() + unit(rng) * (area.max.y() - area.min.y()), z);
      if (std::any_of(taken.begin(), taken.end(), [&](const Vec3& p) { return (p - at).head<2>().norm() < 0.15; }))
        continue;
      taken.push_back(at);
      const int kind = placed % 3;
      geometry::ConvexBody shape;
      RenderedObject seen;
      seen.name = "clutter" + std::to_string(placed);
      seen.position = at;
      if (kind == 0) shape = geometry::ConvexBody::cylinder(0.033, 0.12, 24), seen.shape = "can";
      if (kind == 1) shape = geometry::ConvexBody::box(Vec3(0.08, 0.14, 0.22)), seen.shape = "box";
      if (kind == 2) shape = geometry::ConvexBody::box(Vec3(0.05, 0.05, 0.30)), seen.shape = "post";
      geometry::Pose pose = geometry::Pose::Identity();
      pose.linear() = Eigen::AngleAxisd(unit(rng) * M_PI, Vec3::UnitZ()).toRotationMatrix();
      pose.translation() = at + Vec3(0, 0, 0.5 * (shape.aabb().max.z() - shape.aabb().min.z()));
      vision::RenderBody body;
      body.volume.bodies.push_back(shape.transformed(pose));
      body.colour = kClutter[static_cast<std::size_t>(placed) % std::size(kClutter)];
      out.bodies.push_back(std::move(body));
      out.objects.push_back(seen);
      ++placed;
    }
  }
  vision::RenderOptions render = options.render;
  render.seed = options.seed;
  out.frame = vision::render(out.camera, out.bodies, render);
  return out;
}

std::vector<vision::KnownObject> knownObjects(const Scene& scene, const std::string& type) {
  std::vector<vision::KnownObject> out;
  for (const SceneObject& o : scene.objects()) {
    if (!type.empty() && scene.objectTypes()[static_cast<std::size_t>(o.type)].name != type) continue;
    out.push_back({o.name, o.pose.translation()});
  }
  return out;
}

}  // namespace kvp::cli
