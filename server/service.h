#pragma once
// The KVP service: the state kvp-server owns (the current scene snapshot and
// its planning session, the plans, the metrics) and the handlers of the
// /v1 API (api/openapi.yaml). routes() is the one route table.
//
// Planning runs on a worker pool (Config::plan_threads), never on the HTTP
// threads; each plan holds the scene snapshot it started with, so scene
// changes during planning are safe.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/config.h"
#include "server/http.h"
#include "server/metrics.h"

namespace kvp {
class Scene;
}

namespace kvp::server {

struct PlanJob;
class ExecutionRoutes;

class Service {
 public:
  explicit Service(Config config);
  ~Service();  // stops the workers (cancelling what still runs)

  // Loads Config::scene (if any) on a background thread; /v1/health answers
  // meanwhile and /v1/ready says 503 until it is done.
  void startLoading();

  // The route table: every method and path the server answers.
  std::vector<Route> routes();

  // Records one answered request (metrics, access log).
  void observe(const Request& request, const Response& response, double millis);

  // Asks every queued and running plan to stop (drain timeout, shutdown).
  void cancelAll();
  // Plans queued or running.
  int plansInFlight() const { return in_flight_.load(); }
  // Waits until no plan is queued or running, at most `timeout_ms`; true if none is.
  bool waitForPlans(std::int64_t timeout_ms);

  const Config& config() const { return config_; }

 private:
  struct SceneState;

  Response health(const Request&);
  Response ready(const Request&);
  Response version(const Request&);
  Response metrics(const Request&);
  Response getScene(const Request&);
  Response putScene(const Request&);
  Response addObject(const Request&);
  Response patchObject(const Request&);
  Response deleteObject(const Request&);
  Response postPlan(const Request&);
  Response getPlan(const Request&);
  Response deletePlan(const Request&);
  Response check(const Request&);

  // The current scene state; throws 503 while loading, 404 with none.
  std::shared_ptr<const SceneState> currentScene() const;
  void setScene(std::shared_ptr<const SceneState> next);
  // The new snapshot `next` as the current scene (its session updated from the old one).
  std::shared_ptr<const SceneState> advance(const std::shared_ptr<const SceneState>& from, kvp::Scene next);

  // Reads a domain or problem field: inline text, a name under
  // <root>/domains/, or a path inside the model roots.
  std::pair<std::string, std::string> resolveText(const std::string& value, const std::string& field,
                                                  bool is_problem) const;
  // An absolute path for `written` (relative to `base`), inside a model
  // root; throws 403 otherwise.
  std::string confine(const std::string& written, const std::string& base, const std::string& where) const;

  void submit(const std::shared_ptr<PlanJob>& job);
  void workerLoop();
  std::shared_ptr<PlanJob> findPlan(const std::string& id) const;

  Config config_;
  Metrics metrics_;

  mutable std::mutex scene_mutex_;  // guards scene_ and loading state
  std::mutex edit_mutex_;           // serialises scene changes (read, change, publish)
  std::shared_ptr<const SceneState> scene_;
  bool loading_ = false;
  std::string load_error_;
  std::thread loader_;

  mutable std::mutex plans_mutex_;
  std::condition_variable plans_cv_;  // queue changes, job completion
  std::deque<std::shared_ptr<PlanJob>> queue_;
  std::vector<std::shared_ptr<PlanJob>> plans_;  // every known plan, oldest first
  std::vector<std::thread> workers_;
  bool stopping_ = false;
  std::atomic<int> in_flight_{0};
  std::atomic<int> waiting_{0};  // HTTP threads blocked in a wait: true plan
  std::atomic<std::uint64_t> next_plan_{1};

  // The execution routes (server/routes_execution.h), over DDS when config_.dds_domain >= 0.
  std::unique_ptr<ExecutionRoutes> makeExecutionRoutes();
  std::unique_ptr<ExecutionRoutes> execution_;
};

}  // namespace kvp::server
