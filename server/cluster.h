#pragma once
// Cluster: what replicas of kvp-server sharing one database (the PostgreSQL
// store) coordinate through it. A single server (SQLite, memory) has none;
// Store::cluster() is then nullptr and everything stays in the process.
//
//   replicas    each server has an id (Config::replica_id), unique while it
//               runs (a session lock per id), and a row it renews
//               (heartbeat): the cluster's view of who is alive
//   plan jobs   a plan request is a row of `plans` with the request's
//               JSON; any replica's worker claims the oldest queued one
//               (FOR UPDATE SKIP LOCKED) under a lease it renews while it
//               plans; a job whose lease ran out (its replica died) is
//               claimed again, at most kMaxPlanAttempts times
//   events      NOTIFY on one channel, told to every replica: a job queued,
//               claimed, done; a new scene version
//   executions  a running execution's row names its replica; one whose
//               replica stopped renewing is an orphan, which another
//               replica adopts (stops its robots, marks it interrupted)
//   volumes     the volume cache's decompositions by content key: a mesh
//               one replica decomposed is read by the others
//
// Thread-safe. Every call may throw StoreError (HTTP 503).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "server/store.h"

namespace kvp::geometry {
class SharedVolumes;  // geometry/volume_cache.h
}  // namespace kvp::geometry

namespace kvp::server {

// A write to an execution that another replica has adopted (this one was
// cut off from the database for two leases): the execution must stop here.
class ExecutionAdopted : public StoreError {
 public:
  explicit ExecutionAdopted(const std::string& id)
      : StoreError("execution " + id + " was adopted by another replica (this one missed its heartbeats)") {}
};

// A plan job claimed by this replica.
struct ClaimedPlan {
  std::string id;
  std::string request;  // the request as the replica that took it queued it (JSON text)
  int attempt = 1;      // 1: first claim; more: taken over from replicas that died
};

// A finished plan: what GET answers, and the HTTP status a waiting POST
// answers with (200, or an error's).
struct FinishedPlan {
  std::string body;
  int http_status = 200;
};

// Something another replica (or this one) did, told to every replica.
struct ClusterEvent {
  enum class Kind { kPlanQueued, kPlanClaimed, kPlanDone, kScene };
  Kind kind = Kind::kPlanQueued;
  std::string id;            // the plan (plan events)
  std::string replica;       // who claimed it (kPlanClaimed)
  std::int64_t version = 0;  // the new scene version (kScene)
};

// One replica, as the cluster sees it.
struct ReplicaInfo {
  std::string id, address;
  std::int64_t seen_ms = 0;  // its last heartbeat (ms since the epoch)
  bool alive = false;        // heard from within the lease
};

class Cluster {
 public:
  static constexpr int kMaxPlanAttempts = 3;

  virtual ~Cluster() = default;

  // This replica's id.
  virtual const std::string& replica() const = 0;

  // Renews this replica's row (its advertised address and heartbeat) and
  // the leases of its running executions.
  virtual void heartbeat(const std::string& address) = 0;
  // Every replica seen, alive ones first.
  virtual std::vector<ReplicaInfo> replicas() const = 0;
  // How long a lease (plan job, replica heartbeat) lasts without renewal.
  virtual std::int64_t leaseMs() const = 0;

  // Queues plan `queued.id` with its request (JSON text) for any replica.
  // @throws HttpError 429 when `limit` plans are queued or running in the
  //   whole cluster.
  virtual void enqueuePlan(const StoredRecord& queued, const std::string& request, int limit) = 0;
  // Claims the oldest queued plan, or one whose lease ran out; nullopt:
  // none. A job past kMaxPlanAttempts is finished as an error instead.
  virtual std::optional<ClaimedPlan> claimPlan() = 0;
  // What renewing the leases of running plans found.
  struct Renewal {
    std::vector<std::string> cancelled;  // asked to stop (DELETE on some replica)
    std::vector<std::string> lost;       // no longer this replica's (taken over while it was cut off)
  };
  // Renews the leases of the plans `ids` this replica runs.
  virtual Renewal renewPlans(const std::vector<std::string>& ids) = 0;
  // Writes plan `done.id`'s result while this replica holds its lease;
  // false when it does not (another replica took it over).
  virtual bool finishPlan(const StoredRecord& done, int http_status) = 0;
  // Puts plan `id`, claimed here, back in the queue for any replica (this
  // one is stopping, or cannot plan it yet); the claim does not count as an
  // attempt. False when it is no longer this replica's.
  virtual bool releasePlan(const std::string& id) = 0;
  // Plan `id`'s result once finished (by any replica), else nullopt.
  virtual std::optional<FinishedPlan> finishedPlan(const std::string& id) const = 0;
  // The request of plan `id` (what a replica replays to execute it), or
  // nullopt when it has none (made by a single server, or forgotten).
  virtual std::optional<std::string> planRequest(const std::string& id) const = 0;
  // Asks plan `id` to stop wherever it runs; a queued one is finished as
  // cancelled at once. False: unknown or already finished.
  virtual bool cancelPlan(const std::string& id) = 0;
  // Plans queued or running in the whole cluster.
  virtual int plansInFlight() const = 0;

  // Records `running` (a new execution's first record, state "running")
  // unless another execution runs in the cluster: one at a time, so that
  // never two replicas command one robot. @throws HttpError 409 naming the
  // running execution and its replica.
  virtual void startExecution(const StoredRecord& running) = 0;
  // Running executions nobody runs: those of replicas not heard from for
  // two leases, and this replica's own but `running_here` (from before a
  // restart, or whose interrupted record failed to be written), each taken
  // over by this one (its row now names this replica). The caller stops
  // their robots and records them interrupted.
  virtual std::vector<StoredRecord> adoptOrphanExecutions(const std::string& running_here) = 0;
  // How long ago this replica's last heartbeat reached the database (ms;
  // before the first, since the store opened).
  virtual std::int64_t heartbeatAgeMs() const = 0;

  // Scene `name`'s newest version in the database (0: none): cheap, for
  // replicas to catch up with a change another one made.
  virtual std::int64_t latestSceneVersion(const std::string& name) const = 0;

  // The volume cache's shared level (geometry::SharedVolumes): every
  // replica's decompositions, content-addressed, in the database. Owned by
  // the cluster.
  virtual geometry::SharedVolumes* sharedVolumes() = 0;

  // Calls `handler` with every event, on a thread of the cluster's (one
  // handler; set before the first event matters). Events may be lost while
  // the database is away: callers also poll.
  virtual void onEvent(std::function<void(const ClusterEvent&)> handler) = 0;
};

}  // namespace kvp::server
