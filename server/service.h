#pragma once
// The KVP service: what kvp-server owns — the current scene (SceneStore),
// the plans (PlanQueue), the model roots, the metrics — and the one route
// table of the /v1 API (api/openapi.yaml). The handlers live by family in
// server/routes_*.cpp; health, readiness, version and metrics are here.
//
// Planning runs on the PlanQueue's workers, never on the HTTP threads; each
// plan holds the scene snapshot it started with, so scene changes during
// planning are safe.

#include <cstdint>
#include <memory>
#include <vector>

#include "server/config.h"
#include "server/http.h"
#include "server/metrics.h"
#include "server/model_roots.h"
#include "server/plan_queue.h"
#include "server/routes_check.h"
#include "server/routes_events.h"
#include "server/routes_plan.h"
#include "server/routes_scene.h"
#include "server/routes_ui.h"
#include "server/scene_registry.h"
#include "server/scene_store.h"

namespace kvp::server {

class ExecutionRoutes;

class Service {
 public:
  explicit Service(Config config);
  ~Service();  // stops an execution, then the plan workers (cancelling what still runs), then a scene load

  // Loads Config::scene (if any) on a background thread; /v1/health answers
  // meanwhile and /v1/ready says 503 until it is done. In a cluster, also
  // joins it: heartbeat and plan workers, telling the others `address`
  // (Config::advertise, else the address it listens at).
  void startLoading(const std::string& address);

  // The route table: every method and path the server answers.
  std::vector<Route> routes();

  // Records one answered request (metrics, access log).
  void observe(const Request& request, const Response& response, double millis);

  // Asks every queued and running plan to stop (drain timeout, shutdown).
  void cancelAll() { plans_.cancelAll(); }
  // Plans queued or running.
  int plansInFlight() const { return plans_.inFlight(); }
  // Waits until no plan is queued or running, at most `timeout_ms`; true if none is.
  bool waitForPlans(std::int64_t timeout_ms) { return plans_.waitForAll(timeout_ms); }

  const Config& config() const { return config_; }

  // Ends every GET /v1/events stream (before the HTTP server stops: each
  // holds a thread).
  void stopEvents() { events_->stop(); }

 private:
  Response health(const Request&);
  Response ready(const Request&);
  Response version(const Request&);
  Response metrics(const Request&);
  // GET /v1/replicas: the cluster's replicas (a single server: itself).
  Response replicas(const Request&);

  // The execution routes (server/routes_execution.h), over DDS when
  // config_.dds_domain >= 0, with what they need of the plans and the scene.
  std::unique_ptr<ExecutionRoutes> makeExecutionRoutes();

  // In order of construction; destroyed in reverse (see ~Service).
  Config config_;
  std::unique_ptr<Store> store_;
  Metrics metrics_;
  ModelRoots roots_;
  SceneStore scenes_;
  SceneRegistry registry_;  // scenes_ as "default", and the named scenes
  PlanQueue plans_;
  PlanRoutes plan_routes_;
  SceneRoutes scene_routes_;
  CheckRoutes check_routes_;
  std::unique_ptr<ExecutionRoutes> execution_;
  UiRoutes ui_routes_;
  std::unique_ptr<EventRoutes> events_;
};

}  // namespace kvp::server
