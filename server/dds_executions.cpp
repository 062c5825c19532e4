#include "server/dds_executions.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace kvp::server {

struct Executions::Job {
  std::string id, plan_id;
  double speed = 1.0;
  std::shared_ptr<const Scene> scene;
  execution::ExecutablePlan plan;
  std::unique_ptr<execution::Executor> executor;
  std::thread thread;
  mutable std::mutex mutex;
  std::condition_variable ended_cv;
  bool ended = false;
  execution::ExecutionResult result;  // when ended
};

Executions::Executions(DdsBridge& bridge, execution::ExecutionOptions defaults, int max_kept)
    : bridge_(bridge), defaults_(std::move(defaults)), max_kept_(max_kept) {
  defaults_.validate();
  if (max_kept_ < 1) throw ValidationError("executions: max_kept must be >= 1");
}

Executions::~Executions() {
  std::vector<std::shared_ptr<Job>> jobs;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, job] : jobs_) jobs.push_back(job);
  }
  for (auto& job : jobs) {
    job->executor->cancel();
    if (job->thread.joinable()) job->thread.join();
  }
}

void Executions::setReplanner(execution::Replanner replanner) {
  std::lock_guard lock(mutex_);
  replanner_ = std::move(replanner);
}

std::string Executions::start(const ExecutionRequest& request) {
  if (!request.scene) throw ValidationError("execute: no scene");
  if (!request.plan) throw ValidationError("execute: no plan");
  if (request.plan->result.status != knowledge::PlanStatus::kSolved)
    throw ValidationError("execute: plan " + request.plan_id + " is " +
                          knowledge::toString(request.plan->result.status) + ", not solved");
  if (!std::isfinite(request.speed) || request.speed <= 0.0 || request.speed > 1000.0)
    throw ValidationError("execute: speed must be in (0, 1000]", Location{"", 0, 0, "speed"});
  auto job = std::make_shared<Job>();
  job->plan_id = request.plan_id;
  job->speed = request.speed;
  job->scene = request.scene;
  job->plan = execution::ExecutablePlan::fromScenePlan(*request.plan);
  execution::ExecutionOptions options = defaults_;
  options.speed = request.speed;
  job->executor = std::make_unique<execution::Executor>(job->scene, bridge_, &bridge_, options);
  std::lock_guard lock(mutex_);
  if (const std::string r = runningLocked(); !r.empty())
    throw Error(ErrorCode::kConflict, "execute: execution " + r + " is still running (the robots are shared)");
  if (replanner_) job->executor->setReplanner(replanner_);
  job->id = "x" + std::to_string(next_++);
  jobs_.emplace(job->id, job);
  order_.push_back(job->id);
  // Forget the oldest finished executions beyond max_kept.
  while (static_cast<int>(order_.size()) > max_kept_) {
    auto old = jobs_.find(order_.front());
    bool ended;
    {
      std::lock_guard job_lock(old->second->mutex);
      ended = old->second->ended;
    }
    if (!ended) break;
    if (old->second->thread.joinable()) old->second->thread.join();
    jobs_.erase(old);
    order_.erase(order_.begin());
  }
  job->thread = std::thread([job] {
    execution::ExecutionResult result;
    try {
      result = job->executor->run(job->plan, job->id);
    } catch (const std::exception& e) {
      result.state = execution::ExecutionState::kFailed;
      result.reason = e.what();
    }
    std::lock_guard lock(job->mutex);
    job->result = std::move(result);
    job->ended = true;
    job->ended_cv.notify_all();
  });
  return job->id;
}

std::shared_ptr<Executions::Job> Executions::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) throw NotFoundError("no execution '" + id + "'");
  return it->second;
}

std::string Executions::running() const {
  std::lock_guard lock(mutex_);
  return runningLocked();
}

std::string Executions::runningLocked() const {
  for (const auto& [id, job] : jobs_) {
    std::lock_guard lock(job->mutex);
    if (!job->ended) return id;
  }
  return "";
}

std::string Executions::json(const std::string& id) const {
  std::shared_ptr<Job> job = find(id);
  execution::ExecutionResult result;
  int node;
  {
    std::lock_guard lock(job->mutex);
    if (job->ended) {
      result = job->result;
      node = -1;
    } else {
      execution::Executor::Snapshot s = job->executor->snapshot();
      result = std::move(s.result);
      node = s.current_node;
    }
  }
  nlohmann::ordered_json j;
  j["execution_id"] = job->id;
  j["plan_id"] = job->plan_id;
  j["speed"] = job->speed;
  const nlohmann::ordered_json body = nlohmann::ordered_json::parse(execution::toJson(result, node));
  for (const auto& [k, v] : body.items()) j[k] = v;
  return j.dump();
}

execution::ExecutionState Executions::state(const std::string& id) const {
  std::shared_ptr<Job> job = find(id);
  std::lock_guard lock(job->mutex);
  return job->ended ? job->result.state : job->executor->snapshot().result.state;
}

void Executions::cancel(const std::string& id) {
  std::shared_ptr<Job> job = find(id);
  std::lock_guard lock(job->mutex);
  if (job->ended) throw Error(ErrorCode::kConflict, "execution " + id + " has already ended");
  job->executor->cancel();
}

void Executions::sense(const std::string& id, const std::string& fluent, const std::string& value) {
  std::shared_ptr<Job> job = find(id);
  std::lock_guard lock(job->mutex);
  if (job->ended) throw Error(ErrorCode::kConflict, "execution " + id + " has already ended");
  job->executor->injectSense(fluent, value);
}

bool Executions::wait(const std::string& id, std::chrono::milliseconds timeout) const {
  std::shared_ptr<Job> job = find(id);
  std::unique_lock lock(job->mutex);
  return job->ended_cv.wait_for(lock, timeout, [&] { return job->ended; });
}

std::string Executions::robotsJson() const {
  nlohmann::ordered_json robots = nlohmann::ordered_json::array();
  for (const RobotInfo& r : bridge_.robotInfo()) {
    nlohmann::ordered_json joints = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < r.names.size(); ++i) {
      nlohmann::ordered_json j{{"name", r.names[i]}, {"position", r.positions[i]}};
      if (i < r.velocities.size()) j["velocity"] = r.velocities[i];
      joints.push_back(std::move(j));
    }
    robots.push_back({{"robot", r.robot},
                      {"live", r.live},
                      {"age", r.age},
                      {"stamp_ns", r.stamp_ns},
                      {"samples", r.samples},
                      {"joints", std::move(joints)}});
  }
  return nlohmann::ordered_json{{"robots", std::move(robots)}}.dump();
}

std::string Executions::knowledgeJson() const {
  nlohmann::ordered_json objects = nlohmann::ordered_json::array();
  for (const ObjectInfo& o : bridge_.objectInfo()) {
    objects.push_back({{"object", o.object},
                       {"type", o.type},
                       {"sensor", o.sensor},
                       {"age", o.age},
                       {"confidence", o.confidence},
                       {"pose",
                        {{"position", {o.pose.x, o.pose.y, o.pose.z}},
                         {"orientation", {o.pose.qx, o.pose.qy, o.pose.qz, o.pose.qw}}}},
                       {"attributes", o.attributes}});
  }
  return nlohmann::ordered_json{{"objects", std::move(objects)}, {"invalid_samples", bridge_.invalidSamples()}}.dump();
}

}  // namespace kvp::server
