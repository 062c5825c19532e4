// The PostgreSQL store (postgres://... or postgresql://..., a libpq
// connection URI): the same records as the SQLite store, in a database that
// outlives any one machine and that replicas share (server/cluster.h). One
// connection for the calls, one statement at a time (the lock below), each
// write its own transaction; a second connection LISTENs for the cluster's
// events. The schema version is the row of kvp_schema; kMigrations[i] takes
// version i to i + 1, under a transaction-level advisory lock so that
// servers starting together migrate once.
//
// Each replica holds a session-level advisory lock on its id: a second
// server with the same id is refused (it would adopt the first one's
// executions). Leases are timed by the database's clock, never by a
// replica's, so clocks that differ between machines do not matter.
//
// A lost connection (the database restarted, the network dropped) is made
// again on the next call; a call that fails is a StoreError (HTTP 503),
// never a crash, and the replica lock is taken again with the connection.

#include <spdlog/spdlog.h>
#include <pqxx/pqxx>

#include <atomic>
#include <chrono>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <type_traits>

#include "core/log.h"
#include "geometry/volume_cache.h"
#include "server/cluster.h"
#include "server/store.h"

namespace kvp::server {

namespace {

const char* const kMigrations[] = {
    // 0 -> 1
    "CREATE TABLE counters (name TEXT PRIMARY KEY, value BIGINT NOT NULL);"
    "CREATE TABLE plans (id TEXT PRIMARY KEY, state TEXT NOT NULL, body TEXT NOT NULL, updated_ms BIGINT NOT NULL,"
    "  seq BIGSERIAL);"
    "CREATE TABLE executions (id TEXT PRIMARY KEY, state TEXT NOT NULL, body TEXT NOT NULL,"
    "  updated_ms BIGINT NOT NULL, seq BIGSERIAL);"
    "CREATE INDEX executions_by_state ON executions (state);"
    "CREATE INDEX plans_by_state ON plans (state);"
    "CREATE INDEX plans_by_seq ON plans (seq);"
    "CREATE TABLE scenes (version BIGINT PRIMARY KEY, document TEXT NOT NULL, saved_ms BIGINT NOT NULL);",
    // 1 -> 2: replicas; plans as jobs (request, lease, attempts, cancel,
    // the HTTP status of an error); executions owned by a replica.
    "ALTER TABLE plans ADD COLUMN request TEXT, ADD COLUMN owner TEXT, ADD COLUMN lease_until_ms BIGINT,"
    "  ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0, ADD COLUMN cancel BOOLEAN NOT NULL DEFAULT false,"
    "  ADD COLUMN http_status INTEGER NOT NULL DEFAULT 200;"
    "ALTER TABLE executions ADD COLUMN owner TEXT;"
    "CREATE TABLE replicas (id TEXT PRIMARY KEY, address TEXT NOT NULL, started_ms BIGINT NOT NULL,"
    "  seen_ms BIGINT NOT NULL);",
    // 2 -> 3: scenes by name (the one of before is "default").
    "ALTER TABLE scenes ADD COLUMN name TEXT NOT NULL DEFAULT 'default';"
    "ALTER TABLE scenes DROP CONSTRAINT scenes_pkey;"
    "ALTER TABLE scenes ADD PRIMARY KEY (name, version);",
    // 3 -> 4: the volume cache's shared level (geometry::SharedVolumes).
    "CREATE TABLE volumes (key BIGINT PRIMARY KEY, bytes BYTEA NOT NULL, saved_ms BIGINT NOT NULL);",
};
constexpr int kSchemaVersion = static_cast<int>(sizeof(kMigrations) / sizeof(kMigrations[0]));
// pg_advisory locks: the migration (per transaction), a replica id (per
// session, with the id's hash as second key), the plan queue's count (per
// transaction), the one running execution (per transaction), a scene
// name's versions (per transaction). Arbitrary, fixed keys ("KVP" in
// ASCII, then 1 to 5).
constexpr std::int64_t kMigrationLock = 0x4b5650'01;
constexpr int kReplicaLock = 0x4b5650'02;
constexpr std::int64_t kQueueLock = 0x4b5650'03;
constexpr std::int64_t kExecutionLock = 0x4b5650'04;
constexpr int kSceneLock = 0x4b5650'05;  // with the scene name's hash
constexpr std::chrono::seconds kLockWait{3};
// The channel of the cluster's events. Payloads: "queued ID", "claimed ID
// REPLICA", "done ID", "scene VERSION NAME".
constexpr const char* kChannel = "kvp_events";
// The database's clock in ms since the epoch (leases are timed by it).
constexpr const char* kNow = "(extract(epoch from clock_timestamp()) * 1000)::bigint";

std::int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// The URI without its password (user:PASSWORD@, or ?password= among the
// parameters), for messages and describe().
std::string withoutPassword(std::string uri) {
  const std::size_t scheme = uri.find("://");
  const std::size_t query = uri.find('?');
  const std::size_t at = uri.find('@', scheme == std::string::npos ? 0 : scheme + 3);
  if (scheme != std::string::npos && at != std::string::npos && (query == std::string::npos || at < query)) {
    const std::size_t colon = uri.find(':', scheme + 3);
    if (colon != std::string::npos && colon < at) uri = uri.substr(0, colon) + ":***" + uri.substr(at);
  }
  const std::size_t params = uri.find('?');
  if (params == std::string::npos) return uri;
  for (std::size_t p = uri.find("password=", params); p != std::string::npos; p = uri.find("password=", p + 1)) {
    if (uri[p - 1] != '?' && uri[p - 1] != '&') continue;
    const std::size_t value = p + 9, end = uri.find('&', value);
    uri = uri.substr(0, value) + "***" + (end == std::string::npos ? "" : uri.substr(end));
  }
  return uri;
}

// A monotonic clock in ms (for this process's own ages, never for leases).
std::int64_t steadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// `uri` with the connection's timeouts, unless it sets them itself: a
// database host that stops answering fails a call in seconds (connect 3 s,
// unacknowledged data 10 s, idle keepalives after 5 s), not after the
// system's TCP timeouts of minutes.
std::string withTimeouts(std::string uri) {
  const char* const defaults[][2] = {{"connect_timeout", "3"},  {"keepalives", "1"},
                                     {"keepalives_idle", "5"},  {"keepalives_interval", "2"},
                                     {"keepalives_count", "2"}, {"tcp_user_timeout", "10000"}};
  for (const auto& [key, value] : defaults) {
    const std::size_t q = uri.find('?');
    const bool has = q != std::string::npos && (uri.find(std::string("?") + key + "=", q) != std::string::npos ||
                                                uri.find(std::string("&") + key + "=", q) != std::string::npos);
    if (has) continue;
    uri += (q == std::string::npos ? "?" : "&") + std::string(key) + "=" + value;
  }
  return uri;
}

std::string firstLine(const std::string& text) {
  const std::size_t end = text.find('\n');
  return end == std::string::npos ? text : text.substr(0, end);
}

// The record of a plan that did not get planned: {"plan_id", "state":
// "done", "status", "error"?, "plan": null}.
std::string unplannedBody(const std::string& id, const std::string& status, const std::string& code = "",
                          const std::string& message = "") {
  nlohmann::ordered_json out{{"plan_id", id}, {"state", "done"}, {"status", status}};
  if (!code.empty()) out["error"] = {{"code", code}, {"message", message}, {"where", nullptr}};
  out["plan"] = nullptr;
  return out.dump();
}

// LISTENs on kChannel on a connection of its own and hands each event to
// the handler; made again after the database went away.
class EventListener {
 public:
  EventListener(std::string uri, std::function<void(const ClusterEvent&)> handler)
      : uri_(std::move(uri)), handler_(std::move(handler)), thread_([this] { loop(); }) {}
  ~EventListener() {
    stop_ = true;
    thread_.join();
  }
  EventListener(const EventListener&) = delete;
  EventListener& operator=(const EventListener&) = delete;

 private:
  class Receiver : public pqxx::notification_receiver {
   public:
    Receiver(pqxx::connection_base& c, const EventListener& owner)
        : notification_receiver(c, kChannel), owner_(owner) {}
    void operator()(const std::string& payload, int) override { owner_.deliver(payload); }

   private:
    const EventListener& owner_;
  };

  void deliver(const std::string& payload) const {
    ClusterEvent e;
    const std::size_t space = payload.find(' ');
    if (space == std::string::npos) return;
    const std::string kind = payload.substr(0, space), rest = payload.substr(space + 1);
    if (kind == "queued") {
      e.kind = ClusterEvent::Kind::kPlanQueued;
      e.id = rest;
    } else if (kind == "claimed") {
      e.kind = ClusterEvent::Kind::kPlanClaimed;
      const std::size_t by = rest.find(' ');
      e.id = rest.substr(0, by);
      e.replica = by == std::string::npos ? "" : rest.substr(by + 1);
    } else if (kind == "done") {
      e.kind = ClusterEvent::Kind::kPlanDone;
      e.id = rest;
    } else if (kind == "scene") {
      e.kind = ClusterEvent::Kind::kScene;
      const std::size_t named = rest.find(' ');
      try {
        e.version = std::stoll(rest.substr(0, named));
      } catch (const std::exception&) {
        return;
      }
      e.id = named == std::string::npos ? kDefaultScene : rest.substr(named + 1);
    } else {
      return;
    }
    try {
      handler_(e);
    } catch (const std::exception& ex) {
      log()->error("cluster event '{}': {}", payload, ex.what());
    }
  }

  void loop() {
    while (!stop_) {
      try {
        pqxx::connection c(uri_);
        Receiver receiver(c, *this);
        while (!stop_) c.await_notification(0, 200'000);
      } catch (const std::exception& e) {
        log()->warn("cluster events: {}; listening again in 1 s", firstLine(e.what()));
        for (int i = 0; i < 10 && !stop_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
  }

  std::string uri_;
  std::function<void(const ClusterEvent&)> handler_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class PostgresStore final : public Store, public Cluster, public geometry::SharedVolumes {
 private:
  // Runs `f` in a transaction and commits; a broken connection is made
  // again once (the database restarted); any failure is a StoreError, but
  // for the HttpErrors `f` throws itself (429, a taken scene version).
  template <class F>
  std::invoke_result_t<F&, pqxx::work&> run(const char* what, F&& f) const {
    std::lock_guard lock(mutex_);
    for (int attempt = 0;; ++attempt) {
      try {
        if (!connection_ || !connection_->is_open()) reconnect();
        pqxx::work w(*connection_);
        auto out = f(w);
        w.commit();
        return out;
      } catch (const pqxx::broken_connection& e) {
        connection_.reset();
        if (attempt == 0) continue;
        throw StoreError(std::string(what) + ": the database at " + shown_ +
                         " is not reachable: " + firstLine(e.what()));
      } catch (const HttpError&) {
        throw;
      } catch (const std::exception& e) {
        // A statement that failed leaves the connection usable; one whose
        // connection went during it is found broken at the next call.
        if (connection_ && !connection_->is_open()) connection_.reset();
        throw StoreError(std::string(what) + ": " + firstLine(e.what()));
      }
    }
  }

 public:
  PostgresStore(std::string uri, StoreOptions options)
      : uri_(withTimeouts(uri)), shown_(withoutPassword(uri)), options_(std::move(options)) {
    std::lock_guard lock(mutex_);
    connect();
  }
  ~PostgresStore() override { listener_.reset(); }

  std::string describe() const override { return shown_; }
  Cluster* cluster() override { return this; }

  std::uint64_t next(const std::string& name) override {
    return run("count", [&](pqxx::work& w) {
      pqxx::row r = w.exec_params1(
          "INSERT INTO counters (name, value) VALUES ($1, 1) "
          "ON CONFLICT (name) DO UPDATE SET value = counters.value + 1 RETURNING value",
          name);
      return r[0].as<std::uint64_t>();
    });
  }

  void putPlan(const StoredRecord& plan) override {
    run("write a plan", [&](pqxx::work& w) {
      w.exec_params(
          "INSERT INTO plans (id, state, body, updated_ms) VALUES ($1, $2, $3, $4) ON CONFLICT (id) DO UPDATE SET "
          "state = excluded.state, body = excluded.body, updated_ms = excluded.updated_ms",
          plan.id, plan.state, plan.body, nowMs());
      prunePlans(w);
      return 0;
    });
  }
  std::optional<StoredRecord> plan(const std::string& id) const override { return get("plans", id); }
  std::vector<StoredRecord> plansIn(const std::string& state) const override { return in("plans", state); }

  void putExecution(const StoredRecord& execution) override {
    run("write an execution", [&](pqxx::work& w) {
      putExecutionRow(w, execution);
      return 0;
    });
  }
  std::optional<StoredRecord> execution(const std::string& id) const override { return get("executions", id); }
  std::vector<StoredRecord> executionsIn(const std::string& state) const override { return in("executions", state); }

  // Versions are never replaced: another replica may have written this one.
  void putScene(const std::string& name, std::int64_t version, const std::string& document) override {
    run("write a scene version", [&](pqxx::work& w) {
      // Never at or below the newest version (which may have pruned this
      // one); one writer per name at a time, so that the check holds.
      w.exec_params("SELECT pg_advisory_xact_lock($1, hashtext($2))", kSceneLock, name);
      pqxx::result r = w.exec_params(
          "INSERT INTO scenes (name, version, document, saved_ms) SELECT $1, $2, $3, $4 WHERE NOT EXISTS "
          "(SELECT 1 FROM scenes WHERE name = $1 AND version >= $2) ON CONFLICT (name, version) DO NOTHING",
          name, version, document, nowMs());
      if (r.affected_rows() == 0) throw SceneVersionTaken(version);
      w.exec_params("DELETE FROM scenes WHERE name = $1 AND version <= $2", name,
                    version - static_cast<std::int64_t>(keep_scenes));
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, "scene " + std::to_string(version) + " " + name);
      return 0;
    });
  }
  std::optional<std::pair<std::int64_t, std::string>> latestScene(const std::string& name) const override {
    return run("read the scene", [&](pqxx::work& w) -> std::optional<std::pair<std::int64_t, std::string>> {
      pqxx::result r =
          w.exec_params("SELECT version, document FROM scenes WHERE name = $1 ORDER BY version DESC LIMIT 1", name);
      if (r.empty()) return std::nullopt;
      return std::make_pair(r[0][0].as<std::int64_t>(), r[0][1].as<std::string>());
    });
  }
  std::vector<std::string> sceneNames() const override {
    return run("read the scene names", [&](pqxx::work& w) {
      std::vector<std::string> out;
      for (const pqxx::row& row : w.exec("SELECT DISTINCT name FROM scenes ORDER BY name"))
        out.push_back(row[0].as<std::string>());
      return out;
    });
  }

  // --- Cluster ---------------------------------------------------------------

  const std::string& replica() const override { return options_.replica_id; }
  std::int64_t leaseMs() const override { return options_.lease_ms; }

  void heartbeat(const std::string& address) override {
    const std::int64_t sent = steadyMs();
    run("renew the replica", [&](pqxx::work& w) {
      w.exec_params(std::string("INSERT INTO replicas (id, address, started_ms, seen_ms) VALUES ($1, $2, ") + kNow +
                        ", " + kNow + ") ON CONFLICT (id) DO UPDATE SET address = excluded.address, seen_ms = " + kNow,
                    options_.replica_id, address);
      return 0;
    });
    last_heartbeat_ms_ = sent;
  }

  std::vector<ReplicaInfo> replicas() const override {
    return run("read the replicas", [&](pqxx::work& w) {
      std::vector<ReplicaInfo> out;
      for (const pqxx::row& row : w.exec_params(std::string("SELECT id, address, seen_ms, seen_ms > ") + kNow +
                                                    " - $1 AS alive FROM replicas ORDER BY alive DESC, id",
                                                options_.lease_ms))
        out.push_back(
            {row[0].as<std::string>(), row[1].as<std::string>(), row[2].as<std::int64_t>(), row[3].as<bool>()});
      return out;
    });
  }

  void enqueuePlan(const StoredRecord& queued, const std::string& request, int limit) override {
    run("queue a plan", [&](pqxx::work& w) {
      // One count at a time, so that the limit holds across replicas.
      w.exec_params("SELECT pg_advisory_xact_lock($1)", kQueueLock);
      const int in_flight = w.exec("SELECT count(*) FROM plans WHERE state IN ('queued', 'running')")[0][0].as<int>();
      if (in_flight >= limit) {
        throw HttpError(429, "too_many_requests",
                        "already " + std::to_string(in_flight) +
                            " plans queued or running in the cluster (the limit is " + std::to_string(limit) +
                            "); retry later");
      }
      w.exec_params("INSERT INTO plans (id, state, body, updated_ms, request) VALUES ($1, 'queued', $2, $3, $4)",
                    queued.id, queued.body, nowMs(), request);
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, "queued " + queued.id);
      prunePlans(w);
      return 0;
    });
  }

  std::optional<ClaimedPlan> claimPlan() override {
    for (;;) {
      // A job found cancelled or past its attempts is finished here, and the
      // next one looked for.
      bool again = false;
      std::optional<ClaimedPlan> out = run("claim a plan", [&](pqxx::work& w) -> std::optional<ClaimedPlan> {
        pqxx::result r = w.exec_params(
            std::string("WITH next AS (SELECT id FROM plans WHERE request IS NOT NULL AND "
                        "(state = 'queued' OR (state = 'running' AND lease_until_ms < ") +
                kNow +
                ")) ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED) "
                "UPDATE plans p SET state = 'running', owner = $1, lease_until_ms = " +
                kNow +
                " + $2, attempts = p.attempts + 1, updated_ms = $3, "
                "body = json_build_object('plan_id', p.id, 'state', 'running', 'replica', $1::text)::text "
                "FROM next WHERE p.id = next.id RETURNING p.id, p.request, p.attempts, p.cancel",
            options_.replica_id, options_.lease_ms, nowMs());
        if (r.empty()) return std::nullopt;
        ClaimedPlan c{r[0][0].as<std::string>(), r[0][1].as<std::string>(), r[0][2].as<int>()};
        std::string ended;
        if (r[0][3].as<bool>()) {
          ended = unplannedBody(c.id, "cancelled");
        } else if (c.attempt > kMaxPlanAttempts) {
          ended = unplannedBody(c.id, "error", "interrupted",
                                "the replicas that planned this were stopped " + std::to_string(kMaxPlanAttempts) +
                                    " times before it finished; plan again");
        }
        if (!ended.empty()) {
          finish(w, c.id, ended, c.attempt > kMaxPlanAttempts ? 503 : 200, true);
          again = true;
          return std::nullopt;
        }
        w.exec_params("SELECT pg_notify($1, $2)", kChannel, "claimed " + c.id + " " + options_.replica_id);
        return c;
      });
      if (!again) return out;
    }
  }

  Renewal renewPlans(const std::vector<std::string>& ids) override {
    if (ids.empty()) return {};
    return run("renew plan leases", [&](pqxx::work& w) {
      Renewal out;
      for (const std::string& id : ids) {
        pqxx::result r = w.exec_params(std::string("UPDATE plans SET lease_until_ms = ") + kNow +
                                           " + $3 WHERE id = $1 AND owner = $2 AND state = 'running' RETURNING cancel",
                                       id, options_.replica_id, options_.lease_ms);
        if (r.empty()) {
          out.lost.push_back(id);  // taken over while this replica was cut off
        } else if (r[0][0].as<bool>()) {
          out.cancelled.push_back(id);
        }
      }
      return out;
    });
  }

  bool finishPlan(const StoredRecord& done, int http_status) override {
    return run("finish a plan", [&](pqxx::work& w) { return finish(w, done.id, done.body, http_status, true); });
  }

  bool releasePlan(const std::string& id) override {
    return run("release a plan", [&](pqxx::work& w) {
      pqxx::result r = w.exec_params(
          "UPDATE plans SET state = 'queued', owner = NULL, lease_until_ms = NULL, attempts = attempts - 1, "
          "updated_ms = $3, body = json_build_object('plan_id', id, 'state', 'queued')::text WHERE id = $1 AND "
          "owner = $2 AND state = 'running'",
          id, options_.replica_id, nowMs());
      if (r.affected_rows() == 0) return false;
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, "queued " + id);
      return true;
    });
  }

  std::optional<FinishedPlan> finishedPlan(const std::string& id) const override {
    return run("read a plan", [&](pqxx::work& w) -> std::optional<FinishedPlan> {
      pqxx::result r = w.exec_params("SELECT body, http_status FROM plans WHERE id = $1 AND state = 'done'", id);
      if (r.empty()) return std::nullopt;
      return FinishedPlan{r[0][0].as<std::string>(), r[0][1].as<int>()};
    });
  }

  std::optional<std::string> planRequest(const std::string& id) const override {
    return run("read a plan's request", [&](pqxx::work& w) -> std::optional<std::string> {
      pqxx::result r = w.exec_params("SELECT request FROM plans WHERE id = $1 AND request IS NOT NULL", id);
      if (r.empty()) return std::nullopt;
      return r[0][0].as<std::string>();
    });
  }

  bool cancelPlan(const std::string& id) override {
    return run("cancel a plan", [&](pqxx::work& w) {
      pqxx::result r =
          w.exec_params("UPDATE plans SET cancel = true WHERE id = $1 AND state <> 'done' RETURNING state", id);
      if (r.empty()) return false;
      if (r[0][0].as<std::string>() == "queued") finish(w, id, unplannedBody(id, "cancelled"), 200, false);
      return true;
    });
  }

  int plansInFlight() const override {
    return run("count plans", [&](pqxx::work& w) {
      return w.exec("SELECT count(*) FROM plans WHERE state IN ('queued', 'running')")[0][0].as<int>();
    });
  }

  void startExecution(const StoredRecord& running) override {
    run("start an execution", [&](pqxx::work& w) {
      w.exec_params("SELECT pg_advisory_xact_lock($1)", kExecutionLock);
      pqxx::result r = w.exec_params(
          "SELECT id, coalesce(owner, '?') FROM executions WHERE state = 'running' AND id <> $1 ORDER BY seq LIMIT 1",
          running.id);
      if (!r.empty()) {
        throw HttpError(409, "conflict",
                        "execution " + r[0][0].as<std::string>() + " is running on replica " +
                            r[0][1].as<std::string>() + " (the robots are shared)");
      }
      putExecutionRow(w, running);
      return 0;
    });
  }

  std::vector<StoredRecord> adoptOrphanExecutions(const std::string& running_here) override {
    return run("adopt executions", [&](pqxx::work& w) {
      std::vector<StoredRecord> out;
      for (const pqxx::row& row : w.exec_params(
               std::string("UPDATE executions e SET owner = $1 WHERE e.state = 'running' AND ((e.owner = $1 AND "
                           "e.id <> $2) OR e.owner IS NULL OR (e.owner <> $1 AND NOT EXISTS (SELECT 1 FROM "
                           "replicas r WHERE r.id = e.owner AND r.seen_ms > ") +
                   kNow + " - 2 * $3))) RETURNING e.id, e.state, e.body",
               options_.replica_id, running_here, options_.lease_ms))
        out.push_back({row[0].as<std::string>(), row[1].as<std::string>(), row[2].as<std::string>()});
      return out;
    });
  }

  std::int64_t heartbeatAgeMs() const override { return steadyMs() - last_heartbeat_ms_.load(); }

  std::int64_t latestSceneVersion(const std::string& name) const override {
    return run("read the scene version", [&](pqxx::work& w) {
      return w.exec_params("SELECT coalesce(max(version), 0) FROM scenes WHERE name = $1", name)[0][0]
          .as<std::int64_t>();
    });
  }

  geometry::SharedVolumes* sharedVolumes() override { return this; }

  // --- geometry::SharedVolumes (keys as BIGINT, bit for bit; an entry
  // written again replaces the one there, which a reader found corrupt) ---

  std::optional<std::vector<char>> get(std::uint64_t key) override {
    return run("read a volume", [&](pqxx::work& w) -> std::optional<std::vector<char>> {
      pqxx::result r = w.exec_params("SELECT bytes FROM volumes WHERE key = $1", static_cast<std::int64_t>(key));
      if (r.empty()) return std::nullopt;
      const pqxx::binarystring bytes(r[0][0]);
      return std::vector<char>(bytes.get(), bytes.get() + bytes.size());
    });
  }
  void put(std::uint64_t key, const std::vector<char>& bytes) override {
    run("write a volume", [&](pqxx::work& w) {
      w.exec_params(
          "INSERT INTO volumes (key, bytes, saved_ms) VALUES ($1, $2, $3) "
          "ON CONFLICT (key) DO UPDATE SET bytes = excluded.bytes, saved_ms = excluded.saved_ms",
          static_cast<std::int64_t>(key), pqxx::binarystring(bytes.data(), bytes.size()), nowMs());
      return 0;
    });
  }

  void onEvent(std::function<void(const ClusterEvent&)> handler) override {
    listener_.reset();
    if (handler) listener_ = std::make_unique<EventListener>(uri_, std::move(handler));
  }

 private:
  // With mutex_ held: connect(), but after a failure the same error at once
  // for as long as the attempt took (at least 200 ms), so that calls do not
  // queue up behind connection attempts to a database host that does not
  // answer (each up to connect_timeout).
  void reconnect() const {
    if (last_connect_error_ && steadyMs() < retry_after_ms_) throw *last_connect_error_;
    const std::int64_t start = steadyMs();
    try {
      connect();
      last_connect_error_.reset();
    } catch (const StoreError& e) {
      retry_after_ms_ = steadyMs() + std::max<std::int64_t>(200, steadyMs() - start);
      last_connect_error_ = e;
      throw;
    }
  }

  // With mutex_ held: a fresh connection, the replica lock, the schema.
  void connect() const {
    connection_.reset();
    std::unique_ptr<pqxx::connection> c;
    try {
      c = std::make_unique<pqxx::connection>(uri_);
      // libpqxx would reconnect by itself inside a transaction, as a new
      // session without the replica lock: the store does it instead.
      // (Deprecated in libpqxx 6, where reactivation is still the default.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
      c->inhibit_reactivation(true);
#pragma GCC diagnostic pop
    } catch (const std::exception& e) {
      throw StoreError("cannot connect to " + shown_ + ": " + firstLine(e.what()));
    }
    try {
      // A replica restarted right after a crash may find its old session
      // still holding the lock for a moment (until its backend sees the
      // connection gone): it waits up to kLockWait for it.
      pqxx::nontransaction n(*c);
      const auto until = std::chrono::steady_clock::now() + kLockWait;
      while (!n.exec_params1("SELECT pg_try_advisory_lock($1, hashtext($2))", kReplicaLock, options_.replica_id)[0]
                  .as<bool>()) {
        if (std::chrono::steady_clock::now() >= until) {
          throw StoreError(shown_ + " is in use by another kvp-server with replica id '" + options_.replica_id +
                           "' (give each replica its own replica_id)");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    } catch (const StoreError&) {
      throw;
    } catch (const std::exception& e) {
      throw StoreError("cannot lock " + shown_ + ": " + firstLine(e.what()));
    }
    migrate(*c);
    connection_ = std::move(c);
  }

  void migrate(pqxx::connection& c) const {
    try {
      pqxx::work w(c);
      w.exec_params("SELECT pg_advisory_xact_lock($1)", kMigrationLock);
      w.exec("CREATE TABLE IF NOT EXISTS kvp_schema (version INTEGER NOT NULL)");
      pqxx::result r = w.exec("SELECT version FROM kvp_schema");
      int version = r.empty() ? 0 : r[0][0].as<int>();
      if (r.empty()) w.exec("INSERT INTO kvp_schema (version) VALUES (0)");
      if (version > kSchemaVersion) {
        throw StoreError(shown_ + " has schema version " + std::to_string(version) + "; this kvp-server knows " +
                         std::to_string(kSchemaVersion) + " (a newer server wrote it)");
      }
      for (; version < kSchemaVersion; ++version) w.exec(kMigrations[version]);
      w.exec_params("UPDATE kvp_schema SET version = $1", kSchemaVersion);
      w.commit();
    } catch (const StoreError&) {
      throw;
    } catch (const std::exception& e) {
      throw StoreError("cannot prepare the schema in " + shown_ + ": " + firstLine(e.what()));
    }
  }

  // Plan `id` done with `body`, unless finished already (or, `owned`, no
  // longer this replica's); tells the replicas.
  bool finish(pqxx::work& w, const std::string& id, const std::string& body, int http_status, bool owned) const {
    pqxx::result r = w.exec_params(
        "UPDATE plans SET state = 'done', body = $2, http_status = $3, updated_ms = $4, lease_until_ms = NULL "
        "WHERE id = $1 AND state <> 'done' AND (NOT $5 OR owner = $6)",
        id, body, http_status, nowMs(), owned, options_.replica_id);
    if (r.affected_rows() == 0) return false;
    w.exec_params("SELECT pg_notify($1, $2)", kChannel, "done " + id);
    return true;
  }

  // An execution's row, owned by this replica; unless another replica has
  // adopted it (this one was cut off for two leases): then ExecutionAdopted,
  // and the adopter's record stays.
  void putExecutionRow(pqxx::work& w, const StoredRecord& r) const {
    pqxx::result put = w.exec_params(
        "INSERT INTO executions (id, state, body, updated_ms, owner) VALUES ($1, $2, $3, $4, $5) "
        "ON CONFLICT (id) DO UPDATE SET state = excluded.state, body = excluded.body, "
        "updated_ms = excluded.updated_ms, owner = excluded.owner "
        "WHERE executions.owner IS NULL OR executions.owner = excluded.owner",
        r.id, r.state, r.body, nowMs(), options_.replica_id);
    if (put.affected_rows() == 0) {
      throw ExecutionAdopted(r.id);
    }
  }

  // Every 256th plan write: forgets the plans past the newest keep_plans.
  void prunePlans(pqxx::work& w) {
    if (++plan_writes_ % 256 != 0) return;
    w.exec_params(
        "DELETE FROM plans WHERE state = 'done' AND seq <= (SELECT seq FROM plans ORDER BY seq DESC LIMIT 1 "
        "OFFSET $1)",
        static_cast<std::int64_t>(keep_plans));
  }

  std::vector<StoredRecord> in(const std::string& table, const std::string& state) const {
    return run("read", [&](pqxx::work& w) {
      std::vector<StoredRecord> out;
      for (const pqxx::row& row :
           w.exec_params("SELECT id, state, body FROM " + table + " WHERE state = $1 ORDER BY seq", state))
        out.push_back({row[0].as<std::string>(), row[1].as<std::string>(), row[2].as<std::string>()});
      return out;
    });
  }
  std::optional<StoredRecord> get(const std::string& table, const std::string& id) const {
    return run("read", [&](pqxx::work& w) -> std::optional<StoredRecord> {
      pqxx::result r = w.exec_params("SELECT id, state, body FROM " + table + " WHERE id = $1", id);
      if (r.empty()) return std::nullopt;
      return StoredRecord{r[0][0].as<std::string>(), r[0][1].as<std::string>(), r[0][2].as<std::string>()};
    });
  }

  std::string uri_, shown_;
  StoreOptions options_;
  mutable std::mutex mutex_;
  mutable std::unique_ptr<pqxx::connection> connection_;
  std::atomic<std::uint64_t> plan_writes_{0};
  std::atomic<std::int64_t> last_heartbeat_ms_{steadyMs()};  // the last heartbeat sent, or the store opened
  mutable std::int64_t retry_after_ms_ = 0;                  // reconnect(): fail at once until then
  mutable std::optional<StoreError> last_connect_error_;  // steadyMs() when the last heartbeat was sent (0: none yet)
  std::unique_ptr<EventListener> listener_;
};

}  // namespace

std::unique_ptr<Store> openPostgresStore(const std::string& uri, const StoreOptions& options) {
  return std::make_unique<PostgresStore>(uri, options);
}

}  // namespace kvp::server
