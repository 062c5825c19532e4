#pragma once
// The plan routes of kvp-server (api/openapi.yaml, docs/service.md):
//   POST   /v1/plan        {domain, problem?, scene?, goal?, stay_unless?, search?, limits?, wait?, validate?}
//   GET    /v1/plans/{id}  ?format=json|text|dot
//   DELETE /v1/plans/{id}  -> {plan_id, cancelled}
// A request is read and checked, and its domain and problem parsed, on the
// HTTP thread (so a mistake is a 4xx at once); grounding and search run on
// the PlanQueue's workers. "problem": "scene" plans on the current scene
// with its kvp::Session (the snapshot is the plan's for as long as it runs);
// "scene": NAME picks a named scene (server/scene_registry.h).

#include <functional>

#include "server/config.h"
#include "server/http.h"
#include "server/model_roots.h"
#include "server/plan_queue.h"
#include "server/scene_registry.h"

namespace kvp::server {

struct PlanRequest;

class PlanRoutes {
 public:
  // Sets the plans' recorder (what the store keeps of a plan) and, for a
  // cluster, their rebuilder (another replica's job planned here).
  PlanRoutes(const Config& config, const ModelRoots& roots, SceneRegistry& scenes, PlanQueue& plans);

  // Fills in where a scene plan starts (ScenePlanRequest::problem.arm_at and
  // holding) when the robots are not at home: where the last execution
  // left them. Unset: every plan starts with the arms at home, empty.
  using StartHook = std::function<void(ScenePlanRequest&)>;
  void setStartHook(StartHook hook) { start_hook_ = std::move(hook); }

  Response post(const Request& request);    // POST /v1/plan
  Response get(const Request& request);     // GET /v1/plans/{id}
  Response cancel(const Request& request);  // DELETE /v1/plans/{id}
  // GET /v1/plans: the plans kept in memory, newest first: {"plans": [{"plan_id",
  // "state", "status", "scene"}]} ("scene": a plan on the scene).
  Response list(const Request& request);
  // GET /v1/plans/{id}/motions/{motion}[?frames=N]: motion `motion`
  // (ScenePlanResult::motions index) of a solved scene plan, with its swept
  // volume for a viewer: {"motion", "action", "manipulator", "robot", "from",
  // "to", "seconds", "joint_names", "moves": [[[q...], ...]], "swept":
  // {"hulls": [...]}, "frames": [hulls, ...]} (frames: the arm's links at N
  // configurations along its moves, N <= 60; none by default).
  // @throws HttpError 404 (no plan, no such motion), 409 (not a solved scene
  //   plan), 400 (bad frames).
  Response motion(const Request& request);
  // In a cluster: solved scene plan `id`, planned by another replica, planned
  // again here (on this thread) from its request, and kept, for executing
  // it here; nullptr when it is not such a plan (the caller says why).
  // Planning is deterministic for one request on one scene version: a plan
  // that comes out otherwise is refused. @throws HttpError 409 (the scene
  // changed since, or the plan came out otherwise), StoreError.
  std::shared_ptr<PlanJob> replay(const std::string& id);
  // The newest plan's {"plan_id", "state", "status"}, or null (events).
  nlohmann::ordered_json newest() const;

 private:
  // What a job does on the worker.
  using Work = std::function<void(PlanJob&)>;
  // The request body read and checked; its texts resolved.
  PlanRequest read(const nlohmann::json& body) const;
  // The ScenePlanRequest of `request` (starting at home).
  ScenePlanRequest sceneRequest(const PlanRequest& request) const;
  // A plan on scene snapshot `state` (its snapshot and session are the job's).
  Work scenePlan(const PlanRequest& request, std::shared_ptr<const SceneState> state, ScenePlanRequest spr) const;
  // In a cluster: what another replica needs to plan it (PlanJob::request):
  // {"body" (its texts inline), "domain_name", "problem_name",
  // "scene_version", "arm_at", "holding"}.
  nlohmann::json clusterRequest(nlohmann::json body, const PlanRequest& request, std::uint64_t scene_version,
                                const ScenePlanRequest& spr) const;
  // Makes `job`'s work from a clusterRequest (PlanQueue::Rebuilder); a scene
  // plan needs the same scene version. @throws HttpError (409: the scene changed).
  void rebuild(PlanJob& job, const std::string& request) const;
  // A plan on domain and problem texts, parsed here (a mistake is a 4xx at once).
  Work textPlan(const PlanRequest& request) const;

  StartHook start_hook_;
  const Config& config_;
  const ModelRoots& roots_;
  SceneRegistry& scenes_;
  PlanQueue& plans_;
};

}  // namespace kvp::server
