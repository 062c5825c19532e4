#pragma once
// The scene routes of kvp-server (api/openapi.yaml, docs/service.md):
//   GET    /v1/scene                  -> {version, name, scene}
//   PUT    /v1/scene?base=DIR         a new scene document -> {version, name}
//   POST   /v1/scene/objects          {name, type, at?, pose?, attributes?} -> 201 {version, object}
//   PATCH  /v1/scene/objects/{id}     {at?, pose?, attributes?} -> {version, object}
//   DELETE /v1/scene/objects/{id}     -> {version}
//   GET    /v1/scene/volumes          -> {version, volumes: [{kind, name, type?, hulls}]}
//   GET    /v1/scenes                 -> {scenes: [{name, version}]}
//   GET    /v1/scenes/{name}          as GET /v1/scene, for scene `name`
//   PUT    /v1/scenes/{name}?base=DIR as PUT /v1/scene (a first one makes it)
// ("default" is the scene of /v1/scene; server/scene_registry.h.) Each change is a new snapshot in the SceneStore
// (kvp/scene_edit.h); every file a scene document names must lie inside the model roots, checked before anything is
// read.

#include "server/http.h"
#include "server/model_roots.h"
#include "server/scene_registry.h"
#include "server/scene_store.h"

namespace kvp::server {

class SceneRoutes {
 public:
  SceneRoutes(const ModelRoots& roots, SceneStore& scenes, SceneRegistry& registry)
      : roots_(roots), scenes_(scenes), registry_(registry) {}

  Response get(const Request& request);
  Response put(const Request& request);
  Response list(const Request& request);
  Response getNamed(const Request& request);
  Response putNamed(const Request& request);
  Response addObject(const Request& request);
  Response patchObject(const Request& request);
  Response deleteObject(const Request& request);
  // The convex volumes the planner uses, world frame, arms at home: each
  // hull's vertices and outward triangles (for a viewer).
  Response volumes(const Request& request);

 private:
  // GET and PUT of one scene.
  Response sceneOf(SceneStore& scenes) const;
  Response replaceIn(SceneStore& scenes, const Request& request) const;

  const ModelRoots& roots_;
  SceneStore& scenes_;
  SceneRegistry& registry_;
};

}  // namespace kvp::server
