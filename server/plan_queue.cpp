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
    : config_(config), metrics_(metrics), store_(store), cluster_(store.cluster()) {
  // In a cluster, what a replica that stopped did not finish is taken over
  // once its lease runs out (Cluster::claimPlan); startCluster starts the workers.
  if (cluster_) return;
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

PlanQueue::~PlanQueue() { stop(); }

void PlanQueue::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    for (auto& j : jobs_) {
      j->cancel = true;
      if (cluster_ && j->state == PlanJob::State::kRunning) j->released = true;  // for another replica
    }
  }
  cv_.notify_all();
  for (auto& w : workers_) w.join();
  workers_.clear();
  if (heartbeat_.joinable()) heartbeat_.join();
  if (ticker_.joinable()) ticker_.join();
}

void PlanQueue::startCluster(const std::string& advertised_address) {
  if (!cluster_ || !workers_.empty()) return;
  try {
    cluster_->heartbeat(advertised_address);
  } catch (const std::exception& e) {
    log()->error("cluster: {}", e.what());
  }
  heartbeat_ = std::thread([this, advertised_address] { heartbeatLoop(advertised_address); });
  if (tick_) ticker_ = std::thread([this] { tickLoop(); });
  for (int i = 0; i < config_.plan_threads; ++i) workers_.emplace_back([this] { clusterWorkerLoop(); });
  log()->info("replica '{}' ({}) plans jobs of the cluster in {} ({} workers, lease {} ms)", cluster_->replica(),
              advertised_address, store_.describe(), config_.plan_threads, cluster_->leaseMs());
}

void PlanQueue::eraseLocked(const std::shared_ptr<PlanJob>& job) {
  jobs_.erase(std::remove(jobs_.begin(), jobs_.end(), job), jobs_.end());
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
  std::unique_lock<std::mutex> lock(mutex_);
  if (stopping_) throw HttpError(503, "unavailable", "the server is shutting down");
  if (cluster_) {
    // Kept before it is queued, so that a worker here that claims it at
    // once finds its work made.
    jobs_.push_back(job);
    job->queued_at = Clock::now();
    lock.unlock();
    try {
      StoredRecord r{job->id, "queued", recorder_ ? recorder_(*job, PlanJob::State::kQueued) : "{}"};
      cluster_->enqueuePlan(r, job->request, config_.max_concurrent_plans);
    } catch (...) {
      lock.lock();
      jobs_.erase(std::remove(jobs_.begin(), jobs_.end(), job), jobs_.end());
      throw;
    }
    return;
  }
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

void PlanQueue::wait(PlanJob& job) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cluster_) {
    cv_.wait(lock, [&] { return job.state == PlanJob::State::kDone; });
    return;
  }
  // Planned here, or elsewhere: the store has the answer once an event says
  // so (or, should the event be lost, at the next look, each second).
  int failed_looks = 0;
  for (bool look = false;; look = true) {
    if (job.state == PlanJob::State::kDone || job.elsewhere) return;
    if (look || done_elsewhere_.count(job.id)) {
      done_elsewhere_.erase(job.id);
      lock.unlock();
      std::optional<FinishedPlan> done;
      try {
        done = cluster_->finishedPlan(job.id);
        failed_looks = 0;
      } catch (const StoreError& e) {
        // The store is away: the job is kept there (or lost with it), and
        // the request is not held longer than two looks.
        if (++failed_looks >= 2) {
          throw HttpError(503, "unavailable",
                          std::string(e.what()) + " (plan " + job.id + " is queued: GET /v1/plans/" + job.id +
                              " once the store is back)");
        }
      }
      lock.lock();
      // Unless it finished here meanwhile (then its own results answer).
      if (done && job.state != PlanJob::State::kDone) {
        job.elsewhere = std::move(done);
        jobs_.erase(std::remove_if(jobs_.begin(), jobs_.end(), [&](const auto& p) { return p.get() == &job; }),
                    jobs_.end());  // GET reads the store
        return;
      }
    }
    cv_.wait_for(lock, std::chrono::seconds(1), [&] {
      return job.state == PlanJob::State::kDone || done_elsewhere_.count(job.id) > 0 || stopping_ ||
             (draining_ && job.state != PlanJob::State::kRunning);
    });
    // Shutting down, or draining while the job is not running here (no
    // worker here will take it; it stays queued for the other replicas).
    if ((stopping_ || draining_) && job.state != PlanJob::State::kDone && job.state != PlanJob::State::kRunning) {
      throw HttpError(
          503, "unavailable",
          "the server is shutting down; plan " + job.id + " stays queued: GET /v1/plans/" + job.id + " answers later");
    }
    if (stopping_ && job.state != PlanJob::State::kDone) {
      throw HttpError(503, "unavailable", "the server is shutting down; GET /v1/plans/" + job.id + " answers later");
    }
  }
}

void PlanQueue::runJob(const std::shared_ptr<PlanJob>& job) {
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
  // In a cluster, a job whose lease went elsewhere meanwhile, or that is put
  // back (this replica stops), is not this replica's to answer: its waiter
  // here reads the store's answer, whoever makes it.
  bool hand_back = false;
  if (cluster_) {
    bool lost = false, released = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      lost = job->lost;
      released = job->released;
    }
    try {
      if (released) {
        hand_back = true;
        if (cluster_->releasePlan(job->id)) log()->info("plan {}: put back in the queue for another replica", job->id);
      } else if (lost) {
        hand_back = true;
      } else {
        StoredRecord r{job->id, "done", recorder_ ? recorder_(*job, PlanJob::State::kDone) : "{}"};
        bytes = r.body.size();
        hand_back = !cluster_->finishPlan(r, job->error_status != 0 ? job->error_status : 200);
      }
    } catch (const std::exception& e) {
      // The store is away: answered from memory here; the job's lease runs
      // out and another replica plans it again for the store.
      log()->error("plan {}: {}", job->id, e.what());
    }
    if (hand_back && !released) log()->warn("plan {}: taken over by another replica while it ran here", job->id);
  } else {
    try {
      record(*job, PlanJob::State::kDone, &bytes);
    } catch (const std::exception& e) {
      // Still answered from memory; only a restart loses it.
      log()->error("plan {}: {}", job->id, e.what());
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job->work = nullptr;  // drops the task and its scene snapshot
    --in_flight_;
    if (hand_back) {
      // Another replica's now (or the queue's): its waiter here reads the
      // store, or, draining, is told to ask later.
      job->state = PlanJob::State::kQueued;
      eraseLocked(job);
    } else {
      job->state = PlanJob::State::kDone;
      job->bytes = bytes;
      done_bytes_ += bytes;
      forgetOldLocked();
    }
  }
  cv_.notify_all();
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
    runJob(job);
  }
}

void PlanQueue::clusterWorkerLoop() {
  // How long an idle worker waits for an event before it looks again: jobs
  // whose replica died are found this way (their lease ran out: no event).
  const auto idle = std::chrono::milliseconds(std::clamp<std::int64_t>(cluster_->leaseMs() / 4, 100, 1000));
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // A drain stops the claims; the jobs running go on.
      cv_.wait(lock, [this] { return stopping_ || !draining_; });
      if (stopping_) return;
      seen = wakeups_;
    }
    std::optional<ClaimedPlan> claimed;
    if (!claim_gate_ || claim_gate_()) {
      try {
        claimed = cluster_->claimPlan();
      } catch (const std::exception& e) {
        log()->warn("cluster: cannot claim a plan: {}", e.what());
      }
    }
    if (!claimed) {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait_for(lock, idle, [&] { return stopping_ || wakeups_ != seen; });
      continue;
    }
    std::shared_ptr<PlanJob> job;
    bool put_back = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      put_back = stopping_ || draining_;  // claimed as the drain began
      for (const auto& p : jobs_) {
        if (p->id == claimed->id && p->work && p->state == PlanJob::State::kQueued) job = p;
      }
      if (!job && !put_back) {
        job = std::make_shared<PlanJob>();
        job->id = claimed->id;
        job->request = claimed->request;
        jobs_.erase(std::remove_if(jobs_.begin(), jobs_.end(), [&](const auto& p) { return p->id == claimed->id; }),
                    jobs_.end());
        jobs_.push_back(job);
      }
      if (!put_back) {
        job->state = PlanJob::State::kRunning;
        job->replica = cluster_->replica();
        ++in_flight_;
      }
    }
    if (put_back) {
      try {
        cluster_->releasePlan(claimed->id);
      } catch (const std::exception& e) {
        log()->warn("plan {}: {}", claimed->id, e.what());  // its lease runs out instead
      }
      continue;
    }
    if (!job->work) {
      // Another replica's job (or this one's from before a restart).
      try {
        if (!rebuilder_) throw HttpError(503, "unavailable", "this replica cannot plan yet");
        rebuilder_(*job, claimed->request);
      } catch (...) {
        Response r = responseForCurrentException();
        if (r.status == 503 && claim_gate_ && !claim_gate_()) {
          // Not ready after all (its scene is loading again): for another replica.
          std::lock_guard<std::mutex> lock(mutex_);
          job->released = true;
        }
        job->work = [r](PlanJob& j) {
          j.status = "error";
          j.error_status = r.status;
          j.error = json::parse(r.body);
        };
      }
    }
    if (claimed->attempt > 1) log()->warn("plan {}: taken over (attempt {})", job->id, claimed->attempt);
    runJob(job);
  }
}

void PlanQueue::heartbeatLoop(const std::string& address) {
  const auto every = std::chrono::milliseconds(std::max<std::int64_t>(cluster_->leaseMs() / 3, 50));
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    cv_.wait_for(lock, every, [this] { return stopping_; });
    if (stopping_) return;
    std::vector<std::string> running;
    for (const auto& p : jobs_) {
      if (p->state == PlanJob::State::kRunning) running.push_back(p->id);
    }
    lock.unlock();
    // Only database calls here: the leases must not wait for anything else.
    try {
      cluster_->heartbeat(address);
      const Cluster::Renewal renewal = cluster_->renewPlans(running);
      auto has = [](const std::vector<std::string>& ids, const std::string& id) {
        return std::find(ids.begin(), ids.end(), id) != ids.end();
      };
      lock.lock();
      for (const auto& p : jobs_) {
        if (has(renewal.cancelled, p->id)) p->cancel = true;
        if (has(renewal.lost, p->id)) {
          p->lost = true;
          p->cancel = true;  // its work is another replica's now
        }
      }
      lock.unlock();
      forgetFinishedElsewhere();
    } catch (const std::exception& e) {
      log()->warn("cluster heartbeat: {}", e.what());
    }
    lock.lock();
  }
}

void PlanQueue::tickLoop() {
  const auto every = std::chrono::milliseconds(std::max<std::int64_t>(cluster_->leaseMs() / 3, 50));
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    cv_.wait_for(lock, every, [this] { return stopping_; });
    if (stopping_) return;
    lock.unlock();
    try {
      tick_();
    } catch (const std::exception& e) {
      log()->warn("cluster: {}", e.what());
    }
    lock.lock();
  }
}

void PlanQueue::forgetFinishedElsewhere() {
  std::vector<std::shared_ptr<PlanJob>> old;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto before = Clock::now() - std::chrono::milliseconds(cluster_->leaseMs());
    for (const auto& p : jobs_) {
      if (p->state == PlanJob::State::kQueued && p->queued_at < before && old.size() < 8) old.push_back(p);
    }
  }
  for (const auto& job : old) {
    if (!cluster_->finishedPlan(job->id)) continue;
    std::lock_guard<std::mutex> lock(mutex_);
    if (job->state != PlanJob::State::kQueued) continue;
    done_elsewhere_.insert(job->id);
    eraseLocked(job);
  }
  if (!old.empty()) cv_.notify_all();
}

void PlanQueue::clusterEvent(const ClusterEvent& e) {
  if (!cluster_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    switch (e.kind) {
      case ClusterEvent::Kind::kPlanQueued: ++wakeups_; break;
      case ClusterEvent::Kind::kPlanClaimed:
        // Claimed elsewhere: this replica's copy will not run; its work
        // (and the scene snapshot it holds) goes.
        if (e.replica == cluster_->replica()) return;
        for (const auto& p : jobs_) {
          if (p->id == e.id && p->state == PlanJob::State::kQueued) p->work = nullptr;
        }
        return;
      case ClusterEvent::Kind::kPlanDone: {
        ++wakeups_;  // a worker freed somewhere: perhaps more to claim
        auto it = std::find_if(jobs_.begin(), jobs_.end(), [&](const auto& p) { return p->id == e.id; });
        if (it == jobs_.end() || (*it)->state != PlanJob::State::kQueued) break;
        // Finished elsewhere: its waiter (if any) reads the store; GET does too.
        if (done_elsewhere_.size() > 4096) done_elsewhere_.clear();  // unwaited jobs' ids; waiters look each second
        done_elsewhere_.insert(e.id);
        jobs_.erase(it);
        break;
      }
      case ClusterEvent::Kind::kScene: return;
    }
  }
  cv_.notify_all();
}

void PlanQueue::keepDone(const std::shared_ptr<PlanJob>& job) {
  std::lock_guard<std::mutex> lock(mutex_);
  job->state = PlanJob::State::kDone;
  job->work = nullptr;
  jobs_.erase(std::remove_if(jobs_.begin(), jobs_.end(), [&](const auto& p) { return p->id == job->id; }), jobs_.end());
  jobs_.push_back(job);
  forgetOldLocked();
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
  for (auto& p : jobs_) {
    p->cancel = true;
    if (cluster_ && p->state == PlanJob::State::kRunning) p->released = true;  // for another replica
  }
}

bool PlanQueue::answeredElsewhere(const PlanJob& job) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return job.elsewhere.has_value();
}

bool PlanQueue::waitForAll(std::int64_t timeout_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  draining_ = cluster_ != nullptr;
  cv_.notify_all();  // waiters of jobs no worker here will take
  return cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [this] { return in_flight_.load() == 0; });
}

}  // namespace kvp::server
