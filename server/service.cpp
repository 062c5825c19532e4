#include "server/service.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/log.h"
#include "kvp/version.h"
#include "server/cluster.h"
#include "server/request_body.h"
#include "server/routes_execution.h"

namespace kvp::server {

namespace fs = std::filesystem;
using nlohmann::json;

Service::Service(Config config)
    : config_(std::move(config)),
      store_(openStore(config_.storeSpec(),
                       StoreOptions{config_.replica_id.empty() ? "kvp" : config_.replica_id, config_.lease_ms})),
      roots_(config_.model_roots),
      scenes_(config_.cache_folder, *store_),
      registry_(scenes_, config_.cache_folder, *store_),
      plans_(config_, metrics_, *store_),
      plan_routes_(config_, roots_, registry_, plans_),
      scene_routes_(roots_, scenes_, registry_),
      check_routes_(scenes_),
      execution_(makeExecutionRoutes()),
      ui_routes_(config_.ui_dir.empty() ? defaultUiFolder() : config_.ui_dir) {
  plan_routes_.setStartHook([this](ScenePlanRequest& r) { execution_->startFromLastExecution(r); });
  EventSources sources;
  sources.robots = [this] { return execution_->robotsEvent(); };
  sources.execution = [this] { return execution_->executionEvent(); };
  sources.plan = [this] { return plan_routes_.newest(); };
  sources.arms = [this] { return execution_->armsEvent(); };
  events_ = std::make_unique<EventRoutes>(std::move(sources));
  if (Cluster* cluster = store_->cluster()) {
    plans_.onTick([this] {
      scenes_.catchUp();
      registry_.catchUp();
    });
    // Not while the scene loads: a scene plan claimed then would fail.
    plans_.setClaimGate([this] { return !scenes_.status().loading; });
    cluster->onEvent([this](const ClusterEvent& e) {
      if (e.kind == ClusterEvent::Kind::kScene) {
        // Not on the listener's thread: a new session can take seconds.
        // The heartbeat catches up within a third of a lease; a plan or a
        // change catches up first anyway.
        return;
      }
      plans_.clusterEvent(e);
    });
  }
}

Service::~Service() {
  // The execution routes first, explicitly: they stop a running execution
  // and the DDS bridge while the plans and the scene they use are still
  // there (and, in a cluster, while the heartbeat still renews this
  // replica). Then the plan workers stop, explicitly too: they call the plan
  // routes (the rebuilder), which as members go before them. Then members
  // go in reverse order, and a scene load is waited for. The scene store
  // stops telling the execution routes of new scenes first, and the
  // cluster's event thread stops calling the plans.
  if (Cluster* cluster = store_->cluster()) cluster->onEvent(nullptr);
  scenes_.onChange(nullptr);
  events_.reset();  // its streams ask the execution routes
  execution_.reset();
  plans_.stop();
}

void Service::startLoading(const std::string& address) {
  scenes_.startLoading(config_.scene);
  plans_.startCluster(config_.advertise.empty() ? address : config_.advertise);
}

Response Service::health(const Request&) { return ok(json{{"status", "ok"}}); }

Response Service::ready(const Request&) {
  SceneStore::Status s = scenes_.status();
  if (s.loading) return Response::json(503, errorJson("unavailable", "the scene is still loading"));
  if (!s.load_error.empty()) return Response::json(503, errorJson("unavailable", "no scene: " + s.load_error));
  json out{{"ready", true}, {"replica", config_.replica_id}, {"scene", nullptr}};
  if (s.state) out["scene"] = {{"name", s.state->scene->name()}, {"version", s.state->scene->version()}};
  return ok(out);
}

Response Service::replicas(const Request&) {
  json out = json::array();
  Cluster* cluster = store_->cluster();
  if (!cluster) {
    out.push_back(
        {{"id", config_.replica_id}, {"address", config_.advertised()}, {"alive", true}, {"seen_ms", nullptr}});
    return ok(json{{"replicas", std::move(out)}, {"cluster", false}});
  }
  for (const ReplicaInfo& r : cluster->replicas())
    out.push_back({{"id", r.id}, {"address", r.address}, {"alive", r.alive}, {"seen_ms", r.seen_ms}});
  return ok(json{{"replicas", std::move(out)}, {"cluster", true}, {"plans_in_flight", cluster->plansInFlight()}});
}

Response Service::version(const Request&) {
  return ok(json{{"version", versionString()},
                 {"api", "v1"},
                 {"features", {{"scene_plans", true}, {"checks", true}, {"tls", !config_.tls_cert.empty()}}}});
}

Response Service::metrics(const Request&) {
  std::ostringstream o;
  o << "# HELP kvp_plans_in_flight Plans queued or running.\n# TYPE kvp_plans_in_flight gauge\n"
    << "kvp_plans_in_flight " << plans_.inFlight() << "\n";
  std::shared_ptr<const SceneState> state = scenes_.status().state;
  o << "# HELP kvp_scene_version Version of the current scene (0: none).\n# TYPE kvp_scene_version gauge\n"
    << "kvp_scene_version " << (state ? state->scene->version() : 0) << "\n";
  if (state && state->session) {
    Session::CacheStats cs = state->session->cacheStats();
    o << "# HELP kvp_extern_cache_entries Cached extern answers of the current session.\n"
      << "# TYPE kvp_extern_cache_entries gauge\nkvp_extern_cache_entries " << cs.entries << "\n";
    o << "# HELP kvp_extern_calls_total Extern calls by name.\n# TYPE kvp_extern_calls_total counter\n";
    for (const auto& [name, c] : cs.calls) o << "kvp_extern_calls_total{extern=\"" << name << "\"} " << c.first << "\n";
    o << "# HELP kvp_extern_cache_hits_total Extern calls answered from the cache.\n"
      << "# TYPE kvp_extern_cache_hits_total counter\n";
    for (const auto& [name, c] : cs.calls) {
      o << "kvp_extern_cache_hits_total{extern=\"" << name << "\"} " << c.second << "\n";
    }
  }
  if (!config_.cache_folder.empty()) {
    // The on-disk volume cache: a directory walk, cheap for the few hundred
    // files a scene's decompositions make.
    std::int64_t files = 0, bytes = 0;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(config_.cache_folder, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->is_regular_file(ec)) {
        ++files;
        bytes += static_cast<std::int64_t>(it->file_size(ec));
      }
    }
    o << "# HELP kvp_volume_cache_files Files in the volume cache folder.\n# TYPE kvp_volume_cache_files gauge\n"
      << "kvp_volume_cache_files " << files << "\n"
      << "# HELP kvp_volume_cache_bytes Size of the volume cache folder.\n# TYPE kvp_volume_cache_bytes gauge\n"
      << "kvp_volume_cache_bytes " << bytes << "\n";
  }
  return Response::text(200, metrics_.text(o.str()), "text/plain; version=0.0.4; charset=utf-8");
}

void Service::observe(const Request& req, const Response& res, double millis) {
  metrics_.request(req.method, req.route.empty() ? "(unmatched)" : req.route, res.status, millis);
  logFields(res.status >= 500 ? LogLevel::kError : LogLevel::kInfo, "http",
            {{"method", req.method},
             {"path", req.path},
             {"status", static_cast<long long>(res.status)},
             {"ms", std::round(millis * 100.0) / 100.0},
             {"remote", req.remote}});
}

std::vector<Route> Service::routes() {
  // A handler: member function `f` of `object` (the Service or a route family).
  auto h = [](auto* object, auto f) -> Handler { return [object, f](const Request& r) { return (object->*f)(r); }; };
  return {
      {"GET", "/v1/health", h(this, &Service::health), true},
      {"GET", "/v1/ready", h(this, &Service::ready), true},
      {"GET", "/v1/version", h(this, &Service::version), false},
      {"GET", "/metrics", h(this, &Service::metrics), false},
      {"GET", "/v1/replicas", h(this, &Service::replicas), false},
      // server/routes_scene.cpp
      {"GET", "/v1/scene", h(&scene_routes_, &SceneRoutes::get), false},
      {"GET", "/v1/scene/volumes", h(&scene_routes_, &SceneRoutes::volumes), false},
      {"PUT", "/v1/scene", h(&scene_routes_, &SceneRoutes::put), false},
      {"POST", "/v1/scene/objects", h(&scene_routes_, &SceneRoutes::addObject), false},
      {"PATCH", "/v1/scene/objects/{id}", h(&scene_routes_, &SceneRoutes::patchObject), false},
      {"DELETE", "/v1/scene/objects/{id}", h(&scene_routes_, &SceneRoutes::deleteObject), false},
      {"GET", "/v1/scenes", h(&scene_routes_, &SceneRoutes::list), false},
      {"GET", "/v1/scenes/{name}", h(&scene_routes_, &SceneRoutes::getNamed), false},
      {"PUT", "/v1/scenes/{name}", h(&scene_routes_, &SceneRoutes::putNamed), false},
      // server/routes_plan.cpp
      {"POST", "/v1/plan", h(&plan_routes_, &PlanRoutes::post), false},
      {"GET", "/v1/plans/{id}", h(&plan_routes_, &PlanRoutes::get), false},
      {"DELETE", "/v1/plans/{id}", h(&plan_routes_, &PlanRoutes::cancel), false},
      {"GET", "/v1/plans", h(&plan_routes_, &PlanRoutes::list), false},
      {"GET", "/v1/plans/{id}/motions/{motion}", h(&plan_routes_, &PlanRoutes::motion), false},
      // server/routes_events.cpp
      {"GET", "/v1/events", h(events_.get(), &EventRoutes::events), false},
      // server/routes_ui.cpp: the viewer's files (public: they hold no data)
      {"GET", "/ui", h(&ui_routes_, &UiRoutes::index), true},  // and /ui/ (the router ignores the slash)
      {"GET", "/ui/{file}", h(&ui_routes_, &UiRoutes::file), true},
      {"GET", "/ui/vendor/{file}", h(&ui_routes_, &UiRoutes::file), true},
      // server/routes_check.cpp
      {"POST", "/v1/check", h(&check_routes_, &CheckRoutes::check), false},
      // server/routes_execution.cpp (409 without --dds-domain)
      {"POST", "/v1/execute", h(execution_.get(), &ExecutionRoutes::execute), false},
      {"GET", "/v1/executions/{id}", h(execution_.get(), &ExecutionRoutes::getExecution), false},
      {"POST", "/v1/executions/{id}/cancel", h(execution_.get(), &ExecutionRoutes::cancel), false},
      {"POST", "/v1/sense", h(execution_.get(), &ExecutionRoutes::sense), false},
      {"GET", "/v1/robots", h(execution_.get(), &ExecutionRoutes::robots), false},
      {"GET", "/v1/knowledge", h(execution_.get(), &ExecutionRoutes::knowledge), false},
      {"POST", "/v1/robots/home", h(execution_.get(), &ExecutionRoutes::home), false},
      {"POST", "/v1/robots/{robot}/move", h(execution_.get(), &ExecutionRoutes::move), false},
  };
}

// --- executions (server/routes_execution.cpp) ---------------------------------

std::unique_ptr<ExecutionRoutes> Service::makeExecutionRoutes() {
  ExecutionHost host;
  host.scenePlan = [this](const std::string& id) {
    std::shared_ptr<PlanJob> job = plans_.findKept(id);
    // In a cluster, a plan another replica made is planned again here.
    if ((!job || plans_.answeredElsewhere(*job) || plans_.state(*job) == PlanJob::State::kQueued) && plans_.clustered())
      job = plan_routes_.replay(id);
    if (!job && plans_.stored(id)) {
      throw HttpError(
          409, "conflict",
          "plan '" + id + "' is no longer in memory (made before a restart, or one of the oldest): plan again");
    }
    if (!job) job = plans_.find(id);  // 404
    PlanJob::State state = plans_.state(*job);
    if (state != PlanJob::State::kDone) {
      throw HttpError(409, "conflict", "plan '" + id + "' is still " + stateName(state));
    }
    // Done: the job's results no longer change.
    if (job->scene_name != kDefaultScene) {
      throw HttpError(409, "conflict",
                      "plan '" + id + "' is on scene '" + job->scene_name +
                          "', whose robots this server does not command: only plans on the default scene "
                          "(/v1/scene) are executed");
    }
    if (!job->scene_plan || job->scene_plan->result.status != knowledge::PlanStatus::kSolved) {
      throw HttpError(
          409, "conflict",
          "plan '" + id + "' is " + job->status + ", not a solved plan on the scene (\"problem\": \"scene\")");
    }
    ExecutionRequest request;
    request.scene = job->scene;
    request.plan = job->scene_plan;
    request.plan_id = id;
    request.domain = job->domain;
    request.scene_request = job->scene_request;
    request.session = [this]() { return scenes_.current()->session; };
    return request;
  };
  host.editScene = [this](const std::function<std::optional<Scene>(const Scene&)>& edit) { scenes_.edit(edit); };
  host.store = store_.get();
  host.session = [this]() { return scenes_.current()->session; };
  auto routes = std::make_unique<ExecutionRoutes>(config_.dds_domain, std::move(host), ddsProfile(config_.dds_profile));
  scenes_.onChange([routes = routes.get()](const Scene& scene) { routes->sceneChanged(scene); });
  return routes;
}

}  // namespace kvp::server
