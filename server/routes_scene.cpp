#include "server/routes_scene.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/log.h"
#include "kvp/scene_edit.h"
#include "server/request_body.h"
#include "server/volume_json.h"

namespace kvp::server {

using nlohmann::json;

namespace {

// Every file scene document `doc` names (URDFs, package paths, meshes) must
// lie inside the model roots: checked before Scene::fromJson reads any.
// What is not where the scene reader expects it is left to the reader.
void confineSceneFiles(const ModelRoots& roots, const json& doc, const std::string& base_dir) {
  auto check = [&](const json& v, const std::string& where) {
    if (v.is_string()) roots.confine(v.get<std::string>(), base_dir, where);
  };
  auto each = [&](const char* key, auto&& f) {
    const json* a = JsonReader::optional(doc, key);
    if (!a || !a->is_array()) return;
    for (std::size_t i = 0; i < a->size(); ++i) f((*a)[i], jsonPath(key, i));
  };
  auto shapes = [&](const json& owner, const std::string& path) {
    const json* s = owner.is_object() ? JsonReader::optional(owner, "shapes") : nullptr;
    if (!s || !s->is_array()) return;
    for (std::size_t i = 0; i < s->size(); ++i) {
      const json& sh = (*s)[i];
      if (sh.is_object() && sh.contains("mesh"))
        check(sh["mesh"], jsonPath(jsonPath(jsonPath(path, "shapes"), i), "mesh"));
    }
  };
  each("robots", [&](const json& r, const std::string& path) {
    if (!r.is_object()) return;
    if (r.contains("urdf")) check(r["urdf"], jsonPath(path, "urdf"));
    if (const json* pp = JsonReader::optional(r, "package_paths"); pp && pp->is_array()) {
      for (std::size_t i = 0; i < pp->size(); ++i) check((*pp)[i], jsonPath(jsonPath(path, "package_paths"), i));
    }
  });
  each("object_types", shapes);
  each("obstacles", shapes);
}

ObjectSpec objectSpec(const json& j) {
  kBodyReader.checkFields(j, "", {"name", "type", "at", "pose", "attributes"});
  ObjectSpec s;
  s.name = kBodyReader.requiredString(j, "name", "");
  s.type = kBodyReader.requiredString(j, "type", "");
  s.at = kBodyReader.optionalString(j, "at", "");
  if (const json* p = JsonReader::optional(j, "pose")) s.pose = kBodyReader.pose(*p, "pose");
  if (const json* a = JsonReader::optional(j, "attributes")) s.attributes = kBodyReader.attributes(*a, "attributes");
  return s;
}

// {"version", "object"}: object `name` of the new snapshot.
Response objectAnswer(int status, const SceneState& state, const std::string& name) {
  const Scene& s = *state.scene;
  const SceneObject& object = s.objects()[static_cast<std::size_t>(s.findObject(name))];
  return Response::json(status,
                        nlohmann::ordered_json{{"version", s.version()}, {"object", objectToJson(s, object)}}.dump());
}

}  // namespace

Response SceneRoutes::volumes(const Request&) {
  auto state = scenes_.current();
  if (!state->session) throw HttpError(503, "unavailable", "the scene's session is not prepared");
  using nlohmann::ordered_json;
  ordered_json out = ordered_json::array();
  for (const Session::SceneVolume& v : state->session->volumes()) {
    ordered_json hulls = hullsJson(v.volume);
    const char* kind = v.kind == Session::SceneVolume::Kind::kObstacle ? "obstacle"
                       : v.kind == Session::SceneVolume::Kind::kObject ? "object"
                                                                       : "arm";
    ordered_json entry = {{"kind", kind}, {"name", v.name}};
    if (!v.type.empty()) entry["type"] = v.type;
    entry["hulls"] = std::move(hulls);
    out.push_back(std::move(entry));
  }
  return Response::json(200, ordered_json{{"version", state->scene->version()}, {"volumes", std::move(out)}}.dump());
}

Response SceneRoutes::get(const Request&) { return sceneOf(scenes_); }
Response SceneRoutes::put(const Request& req) { return replaceIn(scenes_, req); }
Response SceneRoutes::getNamed(const Request& req) { return sceneOf(registry_.get(req.params.at("name"))); }
Response SceneRoutes::putNamed(const Request& req) {
  return replaceIn(registry_.getOrMake(req.params.at("name")), req);
}

Response SceneRoutes::list(const Request&) {
  json out = json::array();
  for (const auto& [name, version] : registry_.versions()) {
    out.push_back({{"name", name}, {"version", version > 0 ? json(version) : json(nullptr)}});
  }
  return ok(json{{"scenes", std::move(out)}});
}

Response SceneRoutes::sceneOf(SceneStore& scenes) const {
  auto state = scenes.current();
  const Scene& scene = *state->scene;
  return Response::json(
      200, nlohmann::ordered_json{{"version", scene.version()}, {"name", scene.name()}, {"scene", sceneToJson(scene)}}
               .dump());
}

Response SceneRoutes::replaceIn(SceneStore& scenes, const Request& req) const {
  json doc = parseBody(req);
  std::string base = req.queryValue("base");
  std::string base_dir = base.empty() ? roots_.first() : roots_.confine(base, roots_.first(), "base");
  confineSceneFiles(roots_, doc, base_dir);
  SceneOptions options;
  options.file_roots = roots_.all();  // and every mesh the URDFs name
  Scene scene = Scene::fromJson(req.body, "", base_dir, options);
  auto state = scenes.replace(scene);
  log()->info("scene {} ('{}') replaced (version {})", scenes.name(), state->scene->name(), state->scene->version());
  return ok(json{{"version", state->scene->version()}, {"name", state->scene->name()}});
}

Response SceneRoutes::addObject(const Request& req) {
  json body = parseBody(req);
  ObjectSpec spec = objectSpec(body);
  auto state = scenes_.edit([&](const Scene& scene) -> std::optional<Scene> {
    try {
      return withObject(scene, spec);
    } catch (const Error& e) {
      rethrowAt(e, "");
    }
  });
  return objectAnswer(201, *state, spec.name);
}

Response SceneRoutes::patchObject(const Request& req) {
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"at", "pose", "attributes"});
  ObjectChange change;
  change.at = kBodyReader.optionalString(body, "at", "");
  if (const json* p = JsonReader::optional(body, "pose")) change.pose = kBodyReader.pose(*p, "pose");
  if (const json* a = JsonReader::optional(body, "attributes")) {
    change.attributes = kBodyReader.attributes(*a, "attributes");
  }
  const std::string& id = req.params.at("id");
  auto state = scenes_.edit([&](const Scene& scene) -> std::optional<Scene> {
    try {
      return withObjectChange(scene, id, change);
    } catch (const NotFoundError& e) {
      throw HttpError(404, "not_found", e.message(), "id");
    } catch (const Error& e) {
      rethrowAt(e, "");
    }
  });
  return objectAnswer(200, *state, id);
}

Response SceneRoutes::deleteObject(const Request& req) {
  const std::string& id = req.params.at("id");
  auto state = scenes_.edit([&](const Scene& scene) -> std::optional<Scene> {
    try {
      return withoutObject(scene, id);
    } catch (const NotFoundError& e) {
      throw HttpError(404, "not_found", e.message(), "id");
    }
  });
  return ok(json{{"version", state->scene->version()}});
}

}  // namespace kvp::server
