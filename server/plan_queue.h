#pragma once
// PlanQueue: the plans of kvp-server. POST /v1/plan reads and checks its
// request on the HTTP thread and submits a PlanJob whose `work` does the
// planning; worker threads (Config::plan_threads) take the jobs in order,
// never on an HTTP thread. Finished jobs stay for GET /v1/plans/{id} and
// POST /v1/execute while they are among the newest Config::max_stored_plans
// finished ones and their JSON answers come to at most
// Config::max_stored_plan_bytes (a plan larger than that on its own is
// kept until the next one finishes); the store answers GET for the others.
// The limits answer 429: Config::max_concurrent_plans jobs queued or
// running, and the HTTP threads a `wait: true` request may hold (reserveWait).
// Every job is written to the Store when it is queued and when it is done
// (its GET answer, made by the recorder), so that GET answers for it after a
// restart; plans the last server did not finish are recorded as errors
// ("interrupted") at start, and ids go on from the stored count.
//
// On a store that replicas share (Store::cluster(), server/cluster.h) the
// queue is the database's: submit() queues the job there, and the workers
// of every replica claim jobs from it, this one's own (their work already
// made) or another's (their work made again from the request, by the
// Rebuilder). A heartbeat renews the leases of the jobs running here; a
// job claimed or finished elsewhere is answered from the store. The 429
// limit counts the whole cluster's queue.
// Thread-safe.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "knowledge/solve.h"
#include "kvp/session.h"
#include "server/cluster.h"
#include "server/config.h"
#include "server/metrics.h"
#include "server/store.h"

namespace kvp::server {

struct PlanJob {
  std::string id;
  std::atomic<bool> cancel{false};
  enum class State { kQueued, kRunning, kDone } state = State::kQueued;  // guarded by the PlanQueue's lock
  std::function<void(PlanJob&)> work;                                    // fills the fields below
  // Results, as values (written by the worker before state becomes kDone;
  // the routes turn them into JSON when asked):
  std::string status;                                   // "solved", "unsolvable", ..., "cancelled" or "error"
  std::shared_ptr<const knowledge::Solution> solution;  // what planning produced (a scene plan's too)
  std::shared_ptr<const ScenePlanResult> scene_plan;    // a plan on the scene: the same, with its motions
  int error_status = 0;                                 // an error: its HTTP status and
  nlohmann::json error;                                 // its {"error": {...}} body
  // A solved scene plan, for POST /v1/execute and for replanning during it:
  std::shared_ptr<const Scene> scene;               // the snapshot planned on
  std::shared_ptr<const knowledge::Domain> domain;  // the domain
  ScenePlanRequest scene_request;                   // the request
  std::string scene_name = kDefaultScene;           // which scene it plans on (SceneRegistry)
  std::size_t bytes = 0;                            // its JSON answer when done (guarded by the PlanQueue's lock)
  // In a cluster:
  std::string request;                    // what another replica needs to plan it (JSON text, PlanRoutes)
  std::string replica;                    // who planned it
  std::optional<FinishedPlan> elsewhere;  // its answer, when another replica planned it (guarded by the lock)
  bool lost = false;                      // its lease went to another replica while it ran here (guarded by the lock)
  bool released = false;                  // to be put back in the queue when its work returns (guarded by the lock)
  std::chrono::steady_clock::time_point queued_at{};  // when submit() queued it here
};

// "queued", "running", "done".
const char* stateName(PlanJob::State s);

class PlanQueue {
 public:
  // Starts Config::plan_threads workers; `metrics` counts the finished plans.
  PlanQueue(const Config& config, Metrics& metrics, Store& store);
  ~PlanQueue();  // stop()
  // Cancels what is queued or running (in a cluster: puts what runs here
  // back in the database's queue) and joins the workers; idempotent. Call
  // it before the rebuilder's and recorder's objects go.
  void stop();
  PlanQueue(const PlanQueue&) = delete;
  PlanQueue& operator=(const PlanQueue&) = delete;

  // What GET /v1/plans/{id} answers for `job` in `state` (JSON text): what
  // the store keeps. Set once, before the first submit.
  using Recorder = std::function<std::string(const PlanJob& job, PlanJob::State state)>;
  void setRecorder(Recorder recorder) { recorder_ = std::move(recorder); }
  // In a cluster: makes `job`'s work from `request` (PlanJob::request of
  // another replica's job). @throws HttpError (the job ends as that error).
  using Rebuilder = std::function<void(PlanJob& job, const std::string& request)>;
  void setRebuilder(Rebuilder rebuilder) { rebuilder_ = std::move(rebuilder); }
  // In a cluster: called every third of a lease on a thread of its own (the
  // scenes catch up there: a new session can take seconds, which must not
  // hold up the heartbeat that renews the leases).
  void onTick(std::function<void()> tick) { tick_ = std::move(tick); }
  // In a cluster: the workers claim jobs only while `ready` says so (the
  // scene is loaded). Set before startCluster.
  void setClaimGate(std::function<bool()> ready) { claim_gate_ = std::move(ready); }
  // In a cluster: starts the workers and the heartbeat, which would
  // otherwise claim jobs before the rebuilder is set. (Alone: no-op, the
  // workers are started by the constructor.)
  void startCluster(const std::string& advertised_address);
  // A cluster event (Service passes them on).
  void clusterEvent(const ClusterEvent& event);

  // A new job with the next id ("p1", "p2", ...; the count is the store's),
  // not yet submitted.
  std::shared_ptr<PlanJob> newJob();
  // Records `job` as queued and queues it (its `work` set). @throws
  // HttpError 503 (shutting down), 429 (Config::max_concurrent_plans plans
  // already queued or running), StoreError (503: the store cannot write).
  void submit(const std::shared_ptr<PlanJob>& job);

  // Counts one HTTP thread that waits for its plan, while it lives.
  class WaitSlot {
   public:
    explicit WaitSlot(std::atomic<int>& count) : count_(count) {}
    ~WaitSlot() { --count_; }
    WaitSlot(const WaitSlot&) = delete;
    WaitSlot& operator=(const WaitSlot&) = delete;

   private:
    std::atomic<int>& count_;
  };
  // A slot for a request that waits for its plan (`wait: true`).
  // @throws HttpError 429 when Config::threads minus a reserve (a quarter of
  // them, 1 to 4) already wait, so that health, metrics and cancels are
  // still answered.
  std::unique_ptr<WaitSlot> reserveWait();
  // Blocks until `job` is done: here, or (in a cluster) elsewhere, when
  // PlanJob::elsewhere holds its answer. @throws HttpError 503 (in a
  // cluster, shutting down before it is done).
  void wait(PlanJob& job);

  // The job with id `id`. @throws HttpError 404 (where.path "id").
  std::shared_ptr<PlanJob> find(const std::string& id) const;
  // The same, or nullptr when it is not kept in memory.
  std::shared_ptr<PlanJob> findKept(const std::string& id) const;
  // Every job kept in memory, newest first.
  std::vector<std::shared_ptr<PlanJob>> kept() const;
  // What the store keeps of plan `id` (made by an earlier server, or
  // forgotten here), or nullopt. @throws StoreError.
  std::optional<StoredRecord> stored(const std::string& id) const { return store_.plan(id); }
  // Its state now; once kDone, its results no longer change.
  PlanJob::State state(const PlanJob& job) const;
  // Asks `job` to stop; false if it had already finished.
  bool cancel(PlanJob& job);
  // Asks every queued and running job to stop; in a cluster, the jobs
  // running here are put back in the queue for the other replicas instead.
  void cancelAll();
  // Whether `job` was answered by another replica (its PlanJob::elsewhere).
  bool answeredElsewhere(const PlanJob& job) const;

  // In a cluster: the request of plan `id` (PlanJob::request), or nullopt.
  // @throws StoreError.
  std::optional<std::string> clusterRequest(const std::string& id) const {
    return cluster_ ? cluster_->planRequest(id) : std::nullopt;
  }
  // Keeps `job`, done (planned again here: PlanRoutes::replay), in memory.
  void keepDone(const std::shared_ptr<PlanJob>& job);
  // True on a store that replicas share.
  bool clustered() const { return cluster_ != nullptr; }
  // In a cluster: asks plan `id` to stop wherever it is queued or runs;
  // false when it is unknown or done. @throws StoreError.
  bool cancelInCluster(const std::string& id) { return cluster_ && cluster_->cancelPlan(id); }

  // Jobs queued or running (in a cluster: running here).
  int inFlight() const { return in_flight_.load(); }
  // Waits until no job is queued or running, at most `timeout_ms`; true if
  // none is. In a cluster, the workers first stop claiming (a drain).
  bool waitForAll(std::int64_t timeout_ms);

 private:
  void workerLoop();
  // A worker in a cluster: claims jobs from the store.
  void clusterWorkerLoop();
  // Runs `job` (state kRunning) to its end and records it.
  void runJob(const std::shared_ptr<PlanJob>& job);
  // Renews the replica and the leases of the jobs running here.
  void heartbeatLoop(const std::string& address);
  // Calls tick_ every third of a lease.
  void tickLoop();
  // Drops kept copies of jobs queued here that another replica finished
  // (their done event lost); at most a few store reads per call.
  void forgetFinishedElsewhere();
  // With mutex_ held: erases `job` from the kept ones.
  void eraseLocked(const std::shared_ptr<PlanJob>& job);

  // Writes `job` to the store; `bytes`, if given: the size of its JSON
  // (set before the write, which may throw).
  void record(const PlanJob& job, PlanJob::State state, std::size_t* bytes = nullptr);
  // With mutex_ held: forgets the oldest finished jobs beyond the limits.
  void forgetOldLocked();

  const Config& config_;
  Metrics& metrics_;
  Store& store_;
  Cluster* cluster_;  // nullptr: a single server
  Recorder recorder_;
  Rebuilder rebuilder_;
  std::function<void()> tick_;
  std::function<bool()> claim_gate_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;  // queue changes, job completion
  std::deque<std::shared_ptr<PlanJob>> queue_;
  std::vector<std::shared_ptr<PlanJob>> jobs_;  // every known job, oldest first
  std::size_t done_bytes_ = 0;                  // the bytes of the finished ones
  std::vector<std::thread> workers_;
  bool stopping_ = false;
  std::atomic<int> in_flight_{0};
  std::atomic<int> waiting_{0};  // HTTP threads blocked in wait()
  // In a cluster (guarded by mutex_):
  std::uint64_t wakeups_ = 0;             // events that may have queued a job
  std::set<std::string> done_elsewhere_;  // kept jobs another replica finished, not yet seen by their waiters
  bool draining_ = false;                 // stop claiming (waitForAll)
  std::thread heartbeat_, ticker_;
};

}  // namespace kvp::server
