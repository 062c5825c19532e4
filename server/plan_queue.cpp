#include "server/plan_queue.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/log.h"
#include "core/timing.h"
#include "server/http.h"

namespace kvp::server {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* stateName(PlanJob::State s) {
  switch (s) {
    case PlanJob::State::kQueued: return "queued";
    case PlanJob::State::kRunning: return "running";
    case PlanJob::State::kDone: return "done";
  }
  return "done";
}

PlanQueue::PlanQueue(const Config& config, Metrics& metrics, Store& store)
    : config_(config), metrics_(metrics), store_(store) {
  // Plans the last server queued or ran but did not finish.
  for (const char* state : {"queued", "running"}) {
    for (const StoredRecord& r : store_.plansIn(state)) {
      json error{{"code", "interrupted"},
                 {"message", "kvp-server stopped before this plan finished; plan again"},
                 {"where", nullptr}};
      store_.putPlan(
          {r.id, "done", json{{"plan_id", r.id}, {"state", "done"}, {"status", "error"}, {"error", error}}.dump()});
      log()->warn("plan {} was {} when kvp-server stopped: recorded as interrupted", r.id, state);
    }
  }
  for (int i = 0; i < config_.plan_threads; ++i) workers_.emplace_back([this] { workerLoop(); });
}

PlanQueue::~PlanQueue() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    for (auto& j : jobs_) j->cancel = true;
  }
  cv_.notify_all();
  for (auto& w : workers_) w.join();
}

std::shared_ptr<PlanJob> PlanQueue::newJob() {
  auto job = std::make_shared<PlanJob>();
  job->id = "p" + std::to_string(store_.next("plan"));
  return job;
}

void PlanQueue::record(const PlanJob& job, PlanJob::State state, std::size_t* bytes) {
  if (!recorder_) return;
  StoredRecord r{job.id, stateName(state), recorder_(job, state)};
  if (bytes) *bytes = r.body.size();
  store_.putPlan(std::move(r));
}

void PlanQueue::forgetOldLocked() {
  std::size_t done = 0;
  for (const auto& p : jobs_) done += p->state == PlanJob::State::kDone ? 1 : 0;
  auto over = [&] {
    return done > config_.max_stored_plans || (done > 1 && done_bytes_ > config_.max_stored_plan_bytes);
  };
  for (auto it = jobs_.begin(); over() && it != jobs_.end();) {
    if ((*it)->state == PlanJob::State::kDone) {
      done_bytes_ -= (*it)->bytes;
      it = jobs_.erase(it);
      --done;
    } else {
      ++it;
    }
  }
}

void PlanQueue::submit(const std::shared_ptr<PlanJob>& job) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_) throw HttpError(503, "unavailable", "the server is shutting down");
  if (in_flight_.load() >= config_.max_concurrent_plans) {
    throw HttpError(429, "too_many_requests",
                    "already " + std::to_string(in_flight_.load()) + " plans queued or running (the limit is " +
                        std::to_string(config_.max_concurrent_plans) + "); retry later");
  }
  record(*job, PlanJob::State::kQueued);
  ++in_flight_;
  queue_.push_back(job);
  jobs_.push_back(job);
  cv_.notify_all();
}

std::unique_ptr<PlanQueue::WaitSlot> PlanQueue::reserveWait() {
  int reserve = std::max(1, std::min(4, config_.threads / 4));
  if (++waiting_ > std::max(1, config_.threads - reserve)) {
    --waiting_;
    throw HttpError(429, "too_many_requests",
                    "too many requests are waiting for their plans (" + std::to_string(config_.threads - reserve) +
                        " HTTP threads); retry later or send \"wait\": false");
  }
  return std::make_unique<WaitSlot>(waiting_);
}

void PlanQueue::wait(const PlanJob& job) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return job.state == PlanJob::State::kDone; });
}

void PlanQueue::workerLoop() {
  for (;;) {
    std::shared_ptr<PlanJob> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;
      job = queue_.front();
      queue_.pop_front();
      job->state = PlanJob::State::kRunning;
    }
    auto start = Clock::now();
    if (job->cancel) {
      job->status = "cancelled";  // before it started: no solution
    } else {
      try {
        job->work(*job);
      } catch (...) {
        Response r = responseForCurrentException();
        job->status = "error";
        job->error_status = r.status;
        job->error = json::parse(r.body);
      }
    }
    metrics_.plan(job->status, millisSince(start));
    std::size_t bytes = 0;
    try {
      record(*job, PlanJob::State::kDone, &bytes);
    } catch (const std::exception& e) {
      // Still answered from memory; only a restart loses it.
      log()->error("plan {}: {}", job->id, e.what());
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job->state = PlanJob::State::kDone;
      job->work = nullptr;  // drops the task and its scene snapshot
      job->bytes = bytes;
      done_bytes_ += bytes;
      --in_flight_;
      forgetOldLocked();
    }
    cv_.notify_all();
  }
}

std::shared_ptr<PlanJob> PlanQueue::findKept(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& p : jobs_) {
    if (p->id == id) return p;
  }
  return nullptr;
}

std::vector<std::shared_ptr<PlanJob>> PlanQueue::kept() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {jobs_.rbegin(), jobs_.rend()};
}

std::shared_ptr<PlanJob> PlanQueue::find(const std::string& id) const {
  if (auto job = findKept(id)) return job;
  throw HttpError(404, "not_found", "no plan '" + id + "' (unknown, or forgotten)", "id");
}

PlanJob::State PlanQueue::state(const PlanJob& job) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return job.state;
}

bool PlanQueue::cancel(PlanJob& job) {
  std::lock_guard<std::mutex> lock(mutex_);
  bool running = job.state != PlanJob::State::kDone;
  if (running) job.cancel = true;
  return running;
}

void PlanQueue::cancelAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& p : jobs_) p->cancel = true;
}

bool PlanQueue::waitForAll(std::int64_t timeout_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [this] { return in_flight_.load() == 0; });
}

}  // namespace kvp::server
