#pragma once
// Store: what kvp-server must not lose when it stops or crashes — the plans
// (their GET answer), the executions (state, trace, sensed values, replans),
// every scene version, and the id counters — written through before an HTTP
// answer says the thing exists. Two backends behind one interface:
//
//   sqlite:PATH   the default (a file in the state folder): SQLite in WAL
//                 mode, one writer, a transaction per write, a versioned
//                 schema with migrations (store_sqlite.cpp)
//   memory        nothing survives the process (tests, demos)
//   postgres://USER@HOST:PORT/DB (or postgresql://, any libpq connection URI)
//                 PostgreSQL, a versioned schema with migrations; a lost
//                 connection is made again at the next call
//                 (store_postgres.cpp). Many kvp-servers (replicas) share
//                 one database: its cluster() (server/cluster.h).
//
// Records are JSON documents as text with a few indexed fields; the store
// does not read the documents. Thread-safe. Errors: StoreError (HTTP 503)
// when the store cannot be written (disk full, read-only, locked) or read.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/http.h"

namespace kvp::server {

class StoreError : public HttpError {
 public:
  explicit StoreError(const std::string& message) : HttpError(503, "unavailable", "the store: " + message) {}
};

// The name of the scene of /v1/scene (and of kvp-server's robots).
inline const std::string kDefaultScene = "default";

// A scene version that another replica wrote first (a cluster's store
// never replaces a version): the change must be made again on the newest.
class SceneVersionTaken : public HttpError {
 public:
  explicit SceneVersionTaken(std::int64_t version)
      : HttpError(409, "conflict",
                  "scene version " + std::to_string(version) +
                      " was written by another replica meanwhile: read the scene again and send the change again"),
        version_(version) {}
  std::int64_t version() const { return version_; }

 private:
  std::int64_t version_;
};

class Cluster;

// What a store shared by replicas needs to know of this one (PostgreSQL).
struct StoreOptions {
  std::string replica_id = "kvp";  // unique among the replicas of one database
  std::int64_t lease_ms = 10'000;  // plan job and heartbeat lease
};

// One plan or execution.
struct StoredRecord {
  std::string id;     // "p12", "x3"
  std::string state;  // "queued", "running", "done"; an execution's state ("succeeded", "interrupted", ...)
  std::string body;   // the JSON document (what GET answers)
};

class Store {
 public:
  virtual ~Store() = default;

  // "sqlite:/var/lib/kvp/kvp.db" or "memory".
  virtual std::string describe() const = 0;

  // The next value of counter `name` ("plan", "execution"): 1, 2, ...;
  // after a restart the count goes on.
  virtual std::uint64_t next(const std::string& name) = 0;

  // Inserts or replaces. Plans past the newest `keep_plans` are forgotten.
  virtual void putPlan(const StoredRecord& plan) = 0;
  virtual std::optional<StoredRecord> plan(const std::string& id) const = 0;
  // Plans whose state is `state`, oldest first.
  virtual std::vector<StoredRecord> plansIn(const std::string& state) const = 0;
  virtual void putExecution(const StoredRecord& execution) = 0;
  virtual std::optional<StoredRecord> execution(const std::string& id) const = 0;
  // Executions whose state is `state`, oldest first.
  virtual std::vector<StoredRecord> executionsIn(const std::string& state) const = 0;

  // A version of scene `name` ("default": the scene of /v1/scene; others:
  // /v1/scenes/{name}), its document as GET answers it. Versions of a name
  // past its newest `keep_scenes` are forgotten.
  virtual void putScene(const std::string& name, std::int64_t version, const std::string& document) = 0;
  // Scene `name`'s newest version and its document, or nullopt.
  virtual std::optional<std::pair<std::int64_t, std::string>> latestScene(const std::string& name) const = 0;
  // The names of the stored scenes, sorted.
  virtual std::vector<std::string> sceneNames() const = 0;

  // What replicas sharing this store coordinate through it (server/cluster.h);
  // nullptr for a store of one server (SQLite, memory).
  virtual Cluster* cluster() { return nullptr; }

  std::size_t keep_plans = 100'000;
  std::size_t keep_scenes = 100;
};

// "memory", "sqlite:PATH" (PATH's folder is made if missing), "postgres://...".
// @throws kvp::ValidationError (an unknown kind), StoreError (cannot open,
//   a schema newer than this server knows, the replica id in use).
std::unique_ptr<Store> openStore(const std::string& spec, const StoreOptions& options = {});

std::unique_ptr<Store> makeMemoryStore();
// @throws StoreError.
std::unique_ptr<Store> openSqliteStore(const std::string& path);
// `uri`: a libpq connection URI. Replicas share it (its cluster()).
// @throws StoreError (cannot connect, another running kvp-server has
//   `options.replica_id`, a schema newer than this server knows).
std::unique_ptr<Store> openPostgresStore(const std::string& uri, const StoreOptions& options = {});

}  // namespace kvp::server
