#pragma once
// The execution routes of kvp-server (api/openapi.yaml, docs/dds.md):
//   POST /v1/execute {plan_id, speed?}       -> 202 {execution_id, plan_id, state}
//   GET  /v1/executions/{id}                 -> the execution's state and trace
//   POST /v1/executions/{id}/cancel          -> {execution_id, cancelled}
//   POST /v1/sense {execution_id, fluent, value} -> 202 {execution_id, fluent, value}
//   GET  /v1/robots, GET /v1/knowledge       -> the DDS world model
//   POST /v1/robots/home {speed?}            -> 202 {execution_id, state, moving, unmoved}, or
//                                               200 {execution_id: null, ...} when every arm is home
//   POST /v1/robots/{robot}/move {joints, speed?} -> the same, for the robot's arms to `joints`
// With a DDS domain they run over a DdsBridge and server::Executions; without
// one (kvp-server --dds-domain off, the default) every route answers 409.
//
// Vision detections also change the scene (through the host's editScene, so
// the session keeps its cached answers), by the rules of
// server/scene_detections.h: attributes become knowledge, an unknown object
// is added, a known object seen elsewhere (beyond 5 mm or about 1 degree) is
// moved — unless the running execution holds it, and not onto a place the
// running plan has put an object on; a move during an execution is in its
// trace ("object moved") and, if the object is now elsewhere than the plan
// has it, the execution replans. Detections are applied on one worker
// thread, never on a DDS thread; an unknown object the scene refuses is
// logged once and ignored from then on, a refused pose of a known object is
// logged once (again after a pose has been applied).

#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "server/dds_executions.h"
#include "server/http.h"

namespace kvp::server {

// What the execution routes need from the Service.
struct ExecutionHost {
  // Plan `plan_id`: the scene snapshot it was made on and its solved scene
  // plan (speed left at 1). @throws HttpError 404 (unknown plan), 409 (still
  // running, not solved, not a plan on the scene).
  std::function<ExecutionRequest(const std::string& plan_id)> scenePlan;
  // Calls `edit` with the current scene under the scene edit lock and makes
  // what it returns the current scene (nullopt: no change).
  // @throws what currentScene and `edit` throw.
  std::function<void(const std::function<std::optional<Scene>(const Scene&)>& edit)> editScene;
  // Where the executions are kept (nullptr: in memory only).
  Store* store = nullptr;
  // The current scene's session. @throws HttpError 404 (no scene), 503 (loading).
  std::function<std::shared_ptr<const Session>()> session;
};

class ExecutionRoutes {
 public:
  // `dds_domain` < 0: no DDS. `profile`: how robots are spoken to (the
  // ros2 profile reaches the robots of each scene, sceneChanged).
  // @throws kvp::ValidationError (domain id), kvp::dds::DdsError (the DDS
  // participant cannot be created).
  ExecutionRoutes(int dds_domain, ExecutionHost host, DdsProfile profile = DdsProfile::kKvp);
  ~ExecutionRoutes();  // cancels a running execution and waits for it
  ExecutionRoutes(const ExecutionRoutes&) = delete;
  ExecutionRoutes& operator=(const ExecutionRoutes&) = delete;

  bool enabled() const { return executions_ != nullptr; }

  // A new current scene: with the ros2 profile, its robots are the ones
  // reached (DdsBridge::setRos2Robots). @throws as setRos2Robots.
  void sceneChanged(const Scene& scene);

  // Where a scene plan starts: where the last execution left the arms and
  // what they hold (Executions::lastStanding); nothing changed when none
  // is known (no DDS, no execution yet, the last one did not succeed).
  void startFromLastExecution(ScenePlanRequest& request) const;

  // For GET /v1/events: the robots as GET /v1/robots answers them, or
  // {"robots": [], "dds": false} without DDS.
  nlohmann::ordered_json robotsEvent() const;
  // The running execution, else the latest: its GET answer without the
  // trace ("trace_length" instead, and "running_nodes": the action nodes
  // begun and not ended, one per moving arm); null when there is none.
  nlohmann::ordered_json executionEvent() const;
  // The arms' links where the live joint states have them (Session::
  // armVolumes): {"arms": [{"name", "hulls"}]}; null without DDS, a scene
  // or a live robot.
  nlohmann::ordered_json armsEvent() const;

  // The handlers (the Service's route table lists them).
  Response execute(const Request& request);       // POST /v1/execute
  Response getExecution(const Request& request);  // GET /v1/executions/{id}
  Response cancel(const Request& request);        // POST /v1/executions/{id}/cancel
  Response sense(const Request& request);         // POST /v1/sense
  Response robots(const Request& request);        // GET /v1/robots
  Response knowledge(const Request& request);     // GET /v1/knowledge
  Response home(const Request& request);          // POST /v1/robots/home
  Response move(const Request& request);          // POST /v1/robots/{robot}/move

 private:
  Executions& executions() const;  // @throws HttpError 409 without DDS

  // Every scene robot's live joint state. @throws HttpError 409 (one not live).
  JointsByRobot liveJoints(const Session& session) const;
  // The moves `plan` makes from the live joint states, started as an
  // execution (202), or 200 when no arm has to move.
  Response startMoves(const Session& session, const std::function<ArmMoves(const JointsByRobot&)>& plan,
                      const std::string& plan_id, double speed);

  void queueDetection(const ObjectInfo& object);
  void detectionLoop();
  void applyDetection(const ObjectInfo& object);

  int dds_domain_;
  ExecutionHost host_;
  std::unique_ptr<DdsBridge> bridge_;
  std::unique_ptr<Executions> executions_;

  std::mutex detections_mutex_;
  std::condition_variable detections_cv_;
  std::map<std::string, ObjectInfo> pending_;  // object -> latest detection not yet applied
  std::set<std::string> rejected_;             // unknown objects the scene refused (logged once, then ignored)
  std::set<std::string> warned_;               // known objects whose pose was refused (logged once)
  bool stopping_ = false;
  std::thread detection_thread_;
};

}  // namespace kvp::server
