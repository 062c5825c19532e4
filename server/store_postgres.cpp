// The PostgreSQL store (postgres://... or postgresql://..., a libpq
// connection URI): the same records as the SQLite store, in a database that
// outlives any one machine. One connection, one statement at a time (the
// lock below), each write its own transaction. The schema version is the
// row of kvp_schema; kMigrations[i] takes version i to i + 1, under a
// transaction-level advisory lock so that servers starting together migrate
// once.
//
// One kvp-server per database for now: a session-level advisory lock is
// taken at open, and a second server is refused, as the SQLite store refuses
// a second server on its file (it would mark the first one's running
// executions interrupted). Replicas sharing a database need the leases of
// the scale-out work first.
//
// A lost connection (the database restarted, the network dropped) is made
// again on the next call; a call that fails is a StoreError (HTTP 503),
// never a crash, and the advisory lock is taken again with the connection.

#include <pqxx/pqxx>

#include <chrono>
#include <mutex>
#include <thread>
#include <type_traits>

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
};
constexpr int kSchemaVersion = static_cast<int>(sizeof(kMigrations) / sizeof(kMigrations[0]));
// pg_advisory locks: the migration (per transaction) and the one server
// (per session). Arbitrary, fixed keys ("KVP" in ASCII, then 1 and 2).
constexpr std::int64_t kMigrationLock = 0x4b5650'01;
constexpr std::int64_t kServerLock = 0x4b5650'02;
constexpr std::chrono::seconds kLockWait{3};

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

class PostgresStore final : public Store {
 private:
  // Runs `f` in a transaction and commits; a broken connection is made
  // again once (the database restarted); any failure is a StoreError.
  template <class F>
  std::invoke_result_t<F&, pqxx::work&> run(const char* what, F&& f) const {
    std::lock_guard lock(mutex_);
    for (int attempt = 0;; ++attempt) {
      try {
        if (!connection_ || !connection_->is_open()) connect();
        pqxx::work w(*connection_);
        auto out = f(w);
        w.commit();
        return out;
      } catch (const pqxx::broken_connection& e) {
        connection_.reset();
        if (attempt == 0) continue;
        throw StoreError(std::string(what) + ": the database at " + shown_ +
                         " is not reachable: " + firstLine(e.what()));
      } catch (const StoreError&) {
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
  explicit PostgresStore(std::string uri) : uri_(std::move(uri)), shown_(withoutPassword(uri_)) {
    std::lock_guard lock(mutex_);
    connect();
  }

  std::string describe() const override { return shown_; }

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
      put(w, "plans", plan);
      if (++plan_writes_ % 256 == 0) {
        w.exec_params("DELETE FROM plans WHERE seq <= (SELECT seq FROM plans ORDER BY seq DESC LIMIT 1 OFFSET $1)",
                      static_cast<std::int64_t>(keep_plans));
      }
      return 0;
    });
  }
  std::optional<StoredRecord> plan(const std::string& id) const override { return get("plans", id); }
  std::vector<StoredRecord> plansIn(const std::string& state) const override { return in("plans", state); }

  void putExecution(const StoredRecord& execution) override {
    run("write an execution", [&](pqxx::work& w) {
      put(w, "executions", execution);
      return 0;
    });
  }
  std::optional<StoredRecord> execution(const std::string& id) const override { return get("executions", id); }
  std::vector<StoredRecord> executionsIn(const std::string& state) const override { return in("executions", state); }

  void putScene(std::int64_t version, const std::string& document) override {
    run("write a scene version", [&](pqxx::work& w) {
      w.exec_params(
          "INSERT INTO scenes (version, document, saved_ms) VALUES ($1, $2, $3) "
          "ON CONFLICT (version) DO UPDATE SET document = excluded.document, saved_ms = excluded.saved_ms",
          version, document, nowMs());
      w.exec_params("DELETE FROM scenes WHERE version <= $1", version - static_cast<std::int64_t>(keep_scenes));
      return 0;
    });
  }
  std::optional<std::pair<std::int64_t, std::string>> latestScene() const override {
    return run("read the scene", [&](pqxx::work& w) -> std::optional<std::pair<std::int64_t, std::string>> {
      pqxx::result r = w.exec("SELECT version, document FROM scenes ORDER BY version DESC LIMIT 1");
      if (r.empty()) return std::nullopt;
      return std::make_pair(r[0][0].as<std::int64_t>(), r[0][1].as<std::string>());
    });
  }

 private:
  // With mutex_ held: a fresh connection, the one-server lock, the schema.
  void connect() const {
    connection_.reset();
    std::unique_ptr<pqxx::connection> c;
    try {
      c = std::make_unique<pqxx::connection>(uri_);
      // libpqxx would reconnect by itself inside a transaction, as a new
      // session without the one-server lock: the store does it instead.
      // (Deprecated in libpqxx 6, where reactivation is still the default.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
      c->inhibit_reactivation(true);
#pragma GCC diagnostic pop
    } catch (const std::exception& e) {
      throw StoreError("cannot connect to " + shown_ + ": " + firstLine(e.what()));
    }
    try {
      // A server restarted right after a crash may find the old session
      // still holding the lock for a moment (until its backend sees the
      // connection gone): it waits up to kLockWait for it.
      pqxx::nontransaction n(*c);
      const auto until = std::chrono::steady_clock::now() + kLockWait;
      while (!n.exec_params1("SELECT pg_try_advisory_lock($1)", kServerLock)[0].as<bool>()) {
        if (std::chrono::steady_clock::now() >= until) throw StoreError(shown_ + " is in use by another kvp-server");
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

  static void put(pqxx::work& w, const std::string& table, const StoredRecord& r) {
    w.exec_params("INSERT INTO " + table +
                      " (id, state, body, updated_ms) VALUES ($1, $2, $3, $4) ON CONFLICT (id) DO UPDATE SET "
                      "state = excluded.state, body = excluded.body, updated_ms = excluded.updated_ms",
                  r.id, r.state, r.body, nowMs());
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

  static std::string firstLine(const std::string& text) {
    const std::size_t end = text.find('\n');
    return end == std::string::npos ? text : text.substr(0, end);
  }

  std::string uri_, shown_;
  mutable std::mutex mutex_;
  mutable std::unique_ptr<pqxx::connection> connection_;
  std::uint64_t plan_writes_ = 0;
};

}  // namespace

std::unique_ptr<Store> openPostgresStore(const std::string& uri) { return std::make_unique<PostgresStore>(uri); }

}  // namespace kvp::server
