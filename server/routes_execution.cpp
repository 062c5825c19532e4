#include "server/routes_execution.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/log.h"
#include "kvp/scene_edit.h"

namespace kvp::server {

using nlohmann::json;

namespace {

// The body as a JSON object whose fields are all in `allowed`.
json objectBody(const Request& req, std::initializer_list<const char*> allowed) {
  json j;
  try {
    j = json::parse(req.body);
  } catch (const json::parse_error& e) {
    throw ParseError(std::string("malformed JSON: ") + e.what(), Location{"(body)", 0, 0, {}});
  }
  if (!j.is_object()) throw ValidationError("expected a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    std::string list;
    for (const char* a : allowed) {
      known = known || it.key() == a;
      list += (list.empty() ? "" : ", ") + std::string(a);
    }
    if (!known) {
      throw ValidationError("unknown field '" + it.key() + "' (expected one of: " + list + ")",
                            Location{{}, 0, 0, it.key()});
    }
  }
  return j;
}

std::string requiredString(const json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end())
    throw ValidationError(std::string("missing required field '") + key + "'", Location{{}, 0, 0, key});
  if (!it->is_string() || it->get<std::string>().empty()) {
    throw ValidationError("expected a non-empty string", Location{{}, 0, 0, key});
  }
  return it->get<std::string>();
}

// A planning name as scene files allow it: letters, digits, '_' and '-'.
bool isName(const std::string& s) {
  if (s.empty() || s.size() > 128 || !std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

// A detection's pose as a scene pose; nullopt if it is not finite or its
// quaternion is not (nearly) a unit one.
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

constexpr const char* kEmptyBottle = "isEmptyBottle";

}  // namespace

ExecutionRoutes::ExecutionRoutes(int dds_domain, ExecutionHost host) : dds_domain_(dds_domain), host_(std::move(host)) {
  if (dds_domain_ < 0) return;
  bridge_ = std::make_unique<DdsBridge>(dds_domain_);
  execution::ExecutionOptions options;
  options.state_timeout = 1.0;  // s: a loaded host may delay a 100 Hz state stream by a few hundred ms
  executions_ = std::make_unique<Executions>(*bridge_, options);
  detection_thread_ = std::thread([this] { detectionLoop(); });
  bridge_->onDetection([this](const ObjectInfo& object, bool) { queueDetection(object); });
}

ExecutionRoutes::~ExecutionRoutes() {
  executions_.reset();  // cancels and joins a running execution
  {
    std::lock_guard lock(detections_mutex_);
    stopping_ = true;
  }
  detections_cv_.notify_all();
  if (detection_thread_.joinable()) detection_thread_.join();
  bridge_.reset();  // no more detection callbacks after this
}

std::vector<Route> ExecutionRoutes::routes() {
  auto h = [this](Response (ExecutionRoutes::*f)(const Request&)) {
    return [this, f](const Request& r) { return (this->*f)(r); };
  };
  return {
      {"POST", "/v1/execute", h(&ExecutionRoutes::execute), false},
      {"GET", "/v1/executions/{id}", h(&ExecutionRoutes::getExecution), false},
      {"POST", "/v1/executions/{id}/cancel", h(&ExecutionRoutes::cancel), false},
      {"POST", "/v1/sense", h(&ExecutionRoutes::sense), false},
      {"GET", "/v1/robots", h(&ExecutionRoutes::robots), false},
      {"GET", "/v1/knowledge", h(&ExecutionRoutes::knowledge), false},
  };
}

Executions& ExecutionRoutes::executions() const {
  if (!executions_) {
    throw HttpError(409, "conflict", "DDS is off: start kvp-server with --dds-domain N to execute plans on robots");
  }
  return *executions_;
}

Response ExecutionRoutes::execute(const Request& req) {
  Executions& ex = executions();
  json body = objectBody(req, {"plan_id", "speed"});
  std::string plan_id = requiredString(body, "plan_id");
  double speed = 1.0;
  if (auto it = body.find("speed"); it != body.end()) {
    if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() <= 0.0 ||
        it->get<double>() > 1000.0) {
      throw ValidationError("expected a number in (0, 1000]", Location{{}, 0, 0, "speed"});
    }
    speed = it->get<double>();
  }
  ExecutionRequest request;
  try {
    request = host_.scenePlan(plan_id);
  } catch (const HttpError& e) {
    throw HttpError(e.status(), e.code(), e.message(), "plan_id");
  }
  request.speed = speed;
  std::string id = ex.start(request);
  log()->info("execution {} of plan {} started (speed {})", id, plan_id, speed);
  return Response::json(202, json{{"execution_id", id}, {"plan_id", plan_id}, {"state", "running"}}.dump());
}

Response ExecutionRoutes::getExecution(const Request& req) {
  Executions& ex = executions();
  try {
    return Response::json(200, ex.json(req.params.at("id")));
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "id");
  }
}

Response ExecutionRoutes::cancel(const Request& req) {
  Executions& ex = executions();
  const std::string& id = req.params.at("id");
  try {
    ex.cancel(id);
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "id");
  }
  return Response::json(200, json{{"execution_id", id}, {"cancelled", true}}.dump());
}

Response ExecutionRoutes::sense(const Request& req) {
  Executions& ex = executions();
  json body = objectBody(req, {"execution_id", "fluent", "value"});
  std::string id = requiredString(body, "execution_id");
  std::string fluent = requiredString(body, "fluent");
  std::string value;
  if (auto it = body.find("value"); it != body.end() && it->is_boolean()) {
    value = it->get<bool>() ? "true" : "false";
  } else {
    value = requiredString(body, "value");
  }
  if (fluent.size() > 256 || value.size() > 256) throw ValidationError("fluent and value: at most 256 characters");
  try {
    ex.sense(id, fluent, value);
  } catch (const NotFoundError& e) {
    throw HttpError(404, "not_found", e.message(), "execution_id");
  }
  return Response::json(202, json{{"execution_id", id}, {"fluent", fluent}, {"value", value}}.dump());
}

Response ExecutionRoutes::robots(const Request&) { return Response::json(200, executions().robotsJson()); }

Response ExecutionRoutes::knowledge(const Request&) { return Response::json(200, executions().knowledgeJson()); }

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
  std::string change;  // what was done, for the log
  auto reject = [&](const std::string& why) {
    {
      std::lock_guard lock(detections_mutex_);
      if (!rejected_.insert(object.object).second) return;
    }
    log()->warn("detection of '{}' (sensor {}) ignored: {}", object.object, object.sensor, why);
  };
  try {
    host_.editScene([&](const Scene& scene) -> std::optional<Scene> {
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
      if (index < 0) {
        if (!isName(object.object)) {
          reject("'" + object.object + "' is not a planning name");
          return std::nullopt;
        }
        if (scene.findObjectType(object.type) < 0) {
          reject("unknown object type '" + object.type + "'");
          return std::nullopt;
        }
        std::optional<Pose> pose = scenePose(object.pose);
        if (!pose) {
          reject("its pose is not finite or its quaternion is not a unit one");
          return std::nullopt;
        }
        ObjectSpec spec;
        spec.name = object.object;
        spec.type = object.type;
        spec.pose = *pose;
        spec.attributes = seen;
        change = "added (type " + object.type + ")";
        return withObject(scene, spec);
      }
      const SceneObject& current = scene.objects()[static_cast<std::size_t>(index)];
      std::map<std::string, bool> merged = current.attributes;
      for (const auto& [a, v] : seen) merged[a] = v;
      if (merged == current.attributes) return std::nullopt;
      for (const auto& [a, v] : seen) change += (change.empty() ? "" : ", ") + a + " = " + (v ? "true" : "false");
      ObjectChange c;
      c.attributes = merged;
      return withObjectChange(scene, object.object, c);
    });
  } catch (const HttpError&) {
    return;  // no scene (yet): nothing to change
  } catch (const std::exception& e) {
    reject(e.what());
    return;
  }
  if (!change.empty()) log()->info("vision ({}): object '{}' {}", object.sensor, object.object, change);
}

}  // namespace kvp::server
