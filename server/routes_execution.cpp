#include "server/routes_execution.h"

#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/log.h"
#include "ros2/scene_endpoints.h"
#include "server/request_body.h"
#include "server/scene_detections.h"
#include "server/volume_json.h"

namespace kvp::server {

using nlohmann::json;

namespace {

// The "speed" of a request body: (0, 1000], default 1.
double speedOf(const json& body) {
  double speed = 1.0;
  if (const json* v = JsonReader::optional(body, "speed")) {
    speed = kBodyReader.number(*v, "speed");
    if (!(speed > 0.0 && speed <= 1000.0)) {
      kBodyReader.fail("speed", "expected a number in (0, 1000], got " + showNumber(speed));
    }
  }
  return speed;
}

}  // namespace

ExecutionRoutes::ExecutionRoutes(int dds_domain, ExecutionHost host, DdsProfile profile)
    : dds_domain_(dds_domain), host_(std::move(host)) {
  if (dds_domain_ < 0) return;
  bridge_ = std::make_unique<DdsBridge>(dds_domain_, 0.5, 60.0, profile);
  execution::ExecutionOptions options;
  options.state_timeout = 1.0;  // s: a loaded host may delay a 100 Hz state stream by a few hundred ms
  executions_ = std::make_unique<Executions>(*bridge_, options, 100, host_.store);
  // A succeeded execution moved the objects and sensed their attributes:
  // the scene says so, for the next plan (vision, when it runs, agrees).
  executions_->onSucceeded([this](const Standing& standing, const std::map<std::string, std::string>& sensed) {
    host_.editScene([&](const Scene& scene) -> std::optional<Scene> { return sceneStanding(scene, standing, sensed); });
  });
  detection_thread_ = std::thread([this] { detectionLoop(); });
  bridge_->onDetection([this](const ObjectInfo& object, bool) { queueDetection(object); });
}

ExecutionRoutes::~ExecutionRoutes() {
  {
    std::lock_guard lock(detections_mutex_);
    stopping_ = true;
  }
  detections_cv_.notify_all();
  if (detection_thread_.joinable()) detection_thread_.join();  // it asks executions_
  executions_.reset();                                         // cancels and joins a running execution
  bridge_.reset();                                             // no more detection callbacks after this
}

void ExecutionRoutes::sceneChanged(const Scene& scene) {
  if (bridge_) bridge_->setRos2Robots(ros2::sceneEndpoints(scene));
}

void ExecutionRoutes::startFromLastExecution(ScenePlanRequest& request) const {
  if (!executions_) return;
  std::optional<Standing> standing = executions_->lastStanding();
  if (!standing) return;
  for (const auto& [arm, place] : standing->arm_at) request.problem.arm_at.emplace(arm, place);
  for (const auto& [arm, object] : standing->holding) request.problem.holding.emplace(arm, object);
}

Executions& ExecutionRoutes::executions() const {
  if (!executions_) {
    throw HttpError(409, "conflict", "DDS is off: start kvp-server with --dds-domain N to execute plans on robots");
  }
  return *executions_;
}

Response ExecutionRoutes::execute(const Request& req) {
  Executions& ex = executions();
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"plan_id", "speed"});
  std::string plan_id = kBodyReader.requiredString(body, "plan_id", "");
  const double speed = speedOf(body);
  ExecutionRequest request;
  try {
    request = host_.scenePlan(plan_id);
  } catch (const HttpError& e) {
    throw HttpError(e.status(), e.code(), e.message(), "plan_id");
  }
  request.speed = speed;
  std::string id = ex.start(request);
  log()->info("execution {} of plan {} started (speed {})", id, plan_id, speed);
  json answer{{"execution_id", id}, {"plan_id", plan_id}, {"state", "running"}};
  // What the execution warns of (a plan with no motions) is said at once too.
  if (const std::vector<std::string> warnings = ex.warnings(id); !warnings.empty()) {
    answer["warnings"] = warnings;
    log()->warn("execution {}: {}", id, answer["warnings"].dump());
  }
  return Response::json(202, answer.dump());
}

Response ExecutionRoutes::getExecution(const Request& req) {
  Executions& ex = executions();
  try {
    return Response::json(200, ex.json(req.params.at("id")).dump());
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "id");
  }
}

Response ExecutionRoutes::cancel(const Request& req) {
  Executions& ex = executions();
  const std::string& id = req.params.at("id");
  bool was_running = false;
  try {
    was_running = ex.cancel(id);
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "id");
  }
  return Response::json(200, json{{"execution_id", id}, {"cancelled", was_running}}.dump());
}

Response ExecutionRoutes::sense(const Request& req) {
  Executions& ex = executions();
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"execution_id", "fluent", "value"});
  std::string id = kBodyReader.requiredString(body, "execution_id", "");
  std::string fluent = kBodyReader.requiredString(body, "fluent", "");
  std::string value;
  if (const json* v = JsonReader::optional(body, "value"); v && v->is_boolean()) {
    value = v->get<bool>() ? "true" : "false";
  } else {
    value = kBodyReader.requiredString(body, "value", "");
  }
  if (fluent.size() > 256 || value.size() > 256) throw ValidationError("fluent and value: at most 256 characters");
  try {
    ex.sense(id, fluent, value);
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "execution_id");
  }
  return Response::json(202, json{{"execution_id", id}, {"fluent", fluent}, {"value", value}}.dump());
}

nlohmann::ordered_json ExecutionRoutes::robotsEvent() const {
  if (!executions_) return {{"robots", nlohmann::ordered_json::array()}, {"dds", false}};
  return executions_->robotsJson();
}

nlohmann::ordered_json ExecutionRoutes::executionEvent() const {
  if (!executions_) return nullptr;
  const std::string id = executions_->latest();
  if (id.empty()) return nullptr;
  nlohmann::ordered_json e = executions_->json(id);
  if (e.contains("trace")) {
    // The action nodes begun and not ended since the walk last started
    // (with the arms at once, one per moving arm).
    std::set<int> running;
    for (const auto& entry : e["trace"]) {
      const std::string kind = entry.value("kind", "");
      if (kind == "replan") running.clear();
      if (!entry.contains("node") || !entry["node"].is_number_integer()) continue;
      if (kind == "action") running.insert(entry["node"].get<int>());
      if (kind == "ended") running.erase(entry["node"].get<int>());
    }
    e["running_nodes"] = running;
    e["trace_length"] = e["trace"].size();
    e.erase("trace");
  }
  return e;
}

nlohmann::ordered_json ExecutionRoutes::armsEvent() const {
  if (!bridge_) return nullptr;
  std::shared_ptr<const Session> session = host_.session();
  JointsByRobot at;
  for (const RobotInfo& r : bridge_->robotInfo()) {
    if (!r.live) continue;
    const bool in_scene = std::any_of(session->scene().robots().begin(), session->scene().robots().end(),
                                      [&](const RobotDecl& d) { return d.name == r.robot && !d.manipulators.empty(); });
    if (!in_scene) continue;
    for (std::size_t j = 0; j < r.names.size() && j < r.positions.size(); ++j) at[r.robot][r.names[j]] = r.positions[j];
  }
  if (at.empty()) return nullptr;
  nlohmann::ordered_json arms = nlohmann::ordered_json::array();
  for (const Session::SceneVolume& v : session->armVolumes(at))
    arms.push_back({{"name", v.name}, {"hulls", hullsJson(v.volume)}});
  return {{"arms", std::move(arms)}};
}

Response ExecutionRoutes::robots(const Request&) { return Response::json(200, executions().robotsJson().dump()); }

Response ExecutionRoutes::knowledge(const Request&) { return Response::json(200, executions().knowledgeJson().dump()); }

JointsByRobot ExecutionRoutes::liveJoints(const Session& session) const {
  std::map<std::string, RobotInfo> live;
  for (const RobotInfo& r : bridge_->robotInfo()) live.emplace(r.robot, r);
  JointsByRobot joints;
  for (const RobotDecl& r : session.scene().robots()) {
    if (r.manipulators.empty()) continue;
    auto it = live.find(r.name);
    if (it == live.end() || !it->second.live) {
      throw HttpError(409, "conflict",
                      "robot " + r.name +
                          " is not live: moving it needs its joint state (is its driver on DDS domain " +
                          std::to_string(dds_domain_) + "?)");
    }
    for (std::size_t j = 0; j < it->second.names.size() && j < it->second.positions.size(); ++j)
      joints[r.name][it->second.names[j]] = it->second.positions[j];
  }
  return joints;
}

Response ExecutionRoutes::startMoves(const Session& session, const std::function<ArmMoves(const JointsByRobot&)>& plan,
                                     const std::string& plan_id, double speed) {
  Executions& ex = executions();
  if (const std::string running = ex.running(); !running.empty()) {
    throw HttpError(409, "conflict", "execution " + running + " is still running (the robots are shared)");
  }
  ArmMoves moves;
  try {
    moves = plan(liveJoints(session));
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "robot");
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kConflict) throw;
    throw HttpError(409, "conflict", e.message());
  }
  json moving = json::array();
  for (const ActionMotion& m : moves.motions) moving.push_back(m.manipulator);
  json answer{{"execution_id", nullptr}, {"moving", moving}, {"unmoved", moves.unmoved}};
  if (moves.motions.empty()) return Response::json(200, answer.dump());
  const std::string id = ex.startMoves(session.scenePtr(), moves, plan_id, speed);
  log()->info("execution {} ({}) moves {} (speed {})", id, plan_id, moving.dump(), speed);
  answer["execution_id"] = id;
  answer["state"] = "running";
  return Response::json(202, answer.dump());
}

Response ExecutionRoutes::home(const Request& req) {
  executions();  // 409 without DDS, before the body is read
  json body = req.body.empty() ? json::object() : parseBody(req);
  kBodyReader.checkFields(body, "", {"speed"});
  const double speed = speedOf(body);
  std::shared_ptr<const Session> session = host_.session();
  return startMoves(
      *session, [&](const JointsByRobot& at) { return session->homing(at); }, "home", speed);
}

Response ExecutionRoutes::move(const Request& req) {
  executions();
  json body = parseBody(req);
  kBodyReader.checkFields(body, "", {"joints", "speed"});
  const double speed = speedOf(body);
  const json* joints = JsonReader::optional(body, "joints");
  if (!joints || !joints->is_object() || joints->empty() || joints->size() > 256)
    kBodyReader.fail("joints", "expected an object of joint name -> position, with 1 to 256 joints");
  std::map<std::string, double> target;
  for (const auto& [name, value] : joints->items()) {
    if (name.empty() || name.size() > 256) kBodyReader.fail("joints", "a joint name must have 1 to 256 characters");
    target[name] = kBodyReader.number(value, "joints." + name);
  }
  const std::string& robot = req.params.at("robot");
  std::shared_ptr<const Session> session = host_.session();
  return startMoves(
      *session, [&](const JointsByRobot& at) { return session->moveTo(at, robot, target); }, "move", speed);
}

// --- detections -> scene ------------------------------------------------------

void ExecutionRoutes::queueDetection(const ObjectInfo& object) {
  {
    std::lock_guard lock(detections_mutex_);
    if (stopping_ || rejected_.count(object.object)) return;
    pending_[object.object] = object;
  }
  detections_cv_.notify_one();
}

void ExecutionRoutes::detectionLoop() {
  for (;;) {
    std::map<std::string, ObjectInfo> batch;
    {
      std::unique_lock lock(detections_mutex_);
      detections_cv_.wait(lock, [this] { return stopping_ || !pending_.empty(); });
      if (stopping_) return;
      batch.swap(pending_);
    }
    for (const auto& [name, object] : batch) applyDetection(object);
  }
}

void ExecutionRoutes::applyDetection(const ObjectInfo& object) {
  // What the running execution holds or handles: its pose is the plan's.
  // Where it has put objects the scene does not show there yet: taken.
  const std::set<std::string> held = executions_->handledObjects();
  const std::map<std::string, std::string> plan_places = executions_->planPlaces();
  DetectionEdit edit;
  try {
    host_.editScene([&](const Scene& scene) -> std::optional<Scene> {
      edit = editForDetection(scene, object, held, plan_places);
      return edit.scene;
    });
  } catch (const HttpError&) {
    return;  // no scene (yet): nothing to change
  } catch (const std::exception& e) {
    edit = DetectionEdit{};
    edit.refused = e.what();
  }
  if (!edit.refused.empty()) {
    bool first;
    {
      std::lock_guard lock(detections_mutex_);
      first = edit.refuse_object ? rejected_.insert(object.object).second : warned_.insert(object.object).second;
    }
    if (first) {
      log()->warn("detection of '{}' (sensor {}) {}: {}", object.object, object.sensor,
                  edit.refuse_object ? "ignored" : "partly ignored", edit.refused);
    }
  } else if (edit.moved) {
    std::lock_guard lock(detections_mutex_);
    warned_.erase(object.object);  // a later refusal is logged again
  }
  if (edit.change.empty()) return;
  log()->info("vision ({}): object '{}' {}", object.sensor, object.object, edit.change);
  if (edit.moved && executions_->noteObjectMoved(object.object, edit.change, edit.location))
    log()->info("execution {}: replans for '{}' (now at {})", executions_->running(), object.object,
                edit.location.empty() ? "no named location" : edit.location);
}

}  // namespace kvp::server
