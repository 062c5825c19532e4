// The SQLite store: one connection, one writer (the lock below), WAL so that
// a reader (the sqlite3 shell, a backup) never blocks the server, and
// synchronous=FULL so that a committed write survives a crash of the machine
// too, not only of the process. The schema version is PRAGMA user_version;
// kMigrations[i] takes version i to i + 1, each in its own transaction.
// A second kvp-server on the same file is refused (an flock on PATH.lock):
// it would mark the first one's running executions interrupted.

#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <fcntl.h>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "server/store.h"

namespace kvp::server {

namespace {

const char* const kMigrations[] = {
    // 0 -> 1
    "CREATE TABLE counters (name TEXT PRIMARY KEY, value INTEGER NOT NULL);"
    "CREATE TABLE plans (id TEXT PRIMARY KEY, state TEXT NOT NULL, body TEXT NOT NULL, updated_ms INTEGER NOT NULL);"
    "CREATE TABLE executions (id TEXT PRIMARY KEY, state TEXT NOT NULL, body TEXT NOT NULL,"
    "  updated_ms INTEGER NOT NULL);"
    "CREATE INDEX executions_by_state ON executions (state);"
    "CREATE INDEX plans_by_state ON plans (state);"
    "CREATE TABLE scenes (version INTEGER PRIMARY KEY, document TEXT NOT NULL, saved_ms INTEGER NOT NULL);",
    // 1 -> 2: scenes by name (the one of before is "default").
    "CREATE TABLE named_scenes (name TEXT NOT NULL, version INTEGER NOT NULL, document TEXT NOT NULL,"
    "  saved_ms INTEGER NOT NULL, PRIMARY KEY (name, version));"
    "INSERT INTO named_scenes SELECT 'default', version, document, saved_ms FROM scenes;"
    "DROP TABLE scenes;"
    "ALTER TABLE named_scenes RENAME TO scenes;",
};
constexpr int kSchemaVersion = static_cast<int>(sizeof(kMigrations) / sizeof(kMigrations[0]));

std::int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// SQLite's message for the last failure on `db`, with the system's reason
// when there is one: "disk I/O error (File too large)", "database or disk is
// full (No space left on device)".
// (The system's errno is that of SQLite's latest failed system call: only
// told for the failures that come from one.)
std::string systemReason(sqlite3* db) {
  const int primary = sqlite3_errcode(db) & 0xff;
  const int e = sqlite3_system_errno(db);
  if (e == 0 || (primary != SQLITE_IOERR && primary != SQLITE_FULL && primary != SQLITE_CANTOPEN)) return "";
  return std::string(" (") + std::strerror(e) + ")";
}
std::string whyFailed(sqlite3* db) { return sqlite3_errmsg(db) + systemReason(db); }

// A prepared statement, finalized with the object.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) fail("prepare");
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, const std::string& text) {
    if (sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT) != SQLITE_OK)
      fail("bind");
    return *this;
  }
  Statement& bind(int i, std::int64_t value) {
    if (sqlite3_bind_int64(stmt_, i, value) != SQLITE_OK) fail("bind");
    return *this;
  }
  // True while there is a row.
  bool step() {
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail("write");
  }
  std::string text(int column) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column))) : std::string();
  }
  std::int64_t integer(int column) const { return sqlite3_column_int64(stmt_, column); }

  [[noreturn]] void fail(const char* what) const { throw StoreError(std::string(what) + ": " + whyFailed(db_)); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

class SqliteStore final : public Store {
 public:
  explicit SqliteStore(const std::string& path) : path_(path) {
    std::error_code ec;
    auto folder = std::filesystem::path(path).parent_path();
    if (!folder.empty()) std::filesystem::create_directories(folder, ec);
    lock_fd_ = ::open((path + ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0) throw StoreError("cannot open '" + path + ".lock'");
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(lock_fd_);
      throw StoreError("'" + path + "' is in use by another kvp-server");
    }
    int rc =
        sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) {
      std::string why = db_ ? whyFailed(db_) : sqlite3_errstr(rc);
      close();
      throw StoreError("cannot open '" + path + "': " + why);
    }
    try {
      sqlite3_busy_timeout(db_, 5000);
      exec("PRAGMA journal_mode=WAL");
      exec("PRAGMA synchronous=FULL");
      migrate();
    } catch (...) {
      close();
      throw;
    }
  }
  ~SqliteStore() override { close(); }

  std::string describe() const override { return "sqlite:" + path_; }

  std::uint64_t next(const std::string& name) override {
    std::lock_guard lock(mutex_);
    Statement s(db_,
                "INSERT INTO counters (name, value) VALUES (?1, 1) "
                "ON CONFLICT (name) DO UPDATE SET value = value + 1 RETURNING value");
    s.bind(1, name);
    if (!s.step()) s.fail("count");
    return static_cast<std::uint64_t>(s.integer(0));
  }

  void putPlan(const StoredRecord& plan) override {
    std::lock_guard lock(mutex_);
    put("plans", plan);
    if (++plan_writes_ % 256 == 0) {
      Statement s(db_,
                  "DELETE FROM plans WHERE rowid <= "
                  "(SELECT rowid FROM plans ORDER BY rowid DESC LIMIT 1 OFFSET ?1)");
      s.bind(1, static_cast<std::int64_t>(keep_plans));
      s.step();
    }
  }
  std::optional<StoredRecord> plan(const std::string& id) const override {
    std::lock_guard lock(mutex_);
    return get("plans", id);
  }
  void putExecution(const StoredRecord& execution) override {
    std::lock_guard lock(mutex_);
    put("executions", execution);
  }
  std::optional<StoredRecord> execution(const std::string& id) const override {
    std::lock_guard lock(mutex_);
    return get("executions", id);
  }
  std::vector<StoredRecord> plansIn(const std::string& state) const override {
    std::lock_guard lock(mutex_);
    return in("plans", state);
  }
  std::vector<StoredRecord> executionsIn(const std::string& state) const override {
    std::lock_guard lock(mutex_);
    return in("executions", state);
  }

  void putScene(const std::string& name, std::int64_t version, const std::string& document) override {
    std::lock_guard lock(mutex_);
    exec("BEGIN IMMEDIATE");
    try {
      Statement put(db_, "INSERT OR REPLACE INTO scenes (name, version, document, saved_ms) VALUES (?1, ?2, ?3, ?4)");
      put.bind(1, name).bind(2, version).bind(3, document).bind(4, nowMs());
      put.step();
      Statement prune(db_, "DELETE FROM scenes WHERE name = ?1 AND version <= ?2");
      prune.bind(1, name).bind(2, version - static_cast<std::int64_t>(keep_scenes));
      prune.step();
      exec("COMMIT");
    } catch (...) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }
  std::optional<std::pair<std::int64_t, std::string>> latestScene(const std::string& name) const override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "SELECT version, document FROM scenes WHERE name = ?1 ORDER BY version DESC LIMIT 1");
    s.bind(1, name);
    if (!s.step()) return std::nullopt;
    return std::make_pair(s.integer(0), s.text(1));
  }
  std::vector<std::string> sceneNames() const override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "SELECT DISTINCT name FROM scenes ORDER BY name");
    std::vector<std::string> out;
    while (s.step()) out.push_back(s.text(0));
    return out;
  }

 private:
  void exec(const char* sql) const {
    char* message = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
      std::string why = message ? message + systemReason(db_) : whyFailed(db_);
      sqlite3_free(message);
      throw StoreError(why);
    }
  }

  void migrate() {
    int version = 0;
    {
      // Finalized before the migrations run (an open statement would lock
      // the tables they drop).
      Statement v(db_, "PRAGMA user_version");
      version = v.step() ? static_cast<int>(v.integer(0)) : 0;
    }
    if (version > kSchemaVersion) {
      throw StoreError("'" + path_ + "' has schema version " + std::to_string(version) + "; this kvp-server knows " +
                       std::to_string(kSchemaVersion) + " (a newer server wrote it)");
    }
    for (; version < kSchemaVersion; ++version) {
      exec("BEGIN IMMEDIATE");
      try {
        exec(kMigrations[version]);
        exec(("PRAGMA user_version = " + std::to_string(version + 1)).c_str());
        exec("COMMIT");
      } catch (...) {
        sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
        throw;
      }
    }
  }

  void put(const std::string& table, const StoredRecord& r) {
    std::string sql = "INSERT INTO " + table +
                      " (id, state, body, updated_ms) VALUES (?1, ?2, ?3, ?4) ON CONFLICT (id) DO UPDATE SET "
                      "state = excluded.state, body = excluded.body, updated_ms = excluded.updated_ms";
    Statement s(db_, sql.c_str());
    s.bind(1, r.id).bind(2, r.state).bind(3, r.body).bind(4, nowMs());
    s.step();
  }
  std::vector<StoredRecord> in(const std::string& table, const std::string& state) const {
    std::string sql = "SELECT id, state, body FROM " + table + " WHERE state = ?1 ORDER BY rowid";
    Statement s(db_, sql.c_str());
    s.bind(1, state);
    std::vector<StoredRecord> out;
    while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2)});
    return out;
  }
  std::optional<StoredRecord> get(const std::string& table, const std::string& id) const {
    std::string sql = "SELECT id, state, body FROM " + table + " WHERE id = ?1";
    Statement s(db_, sql.c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return StoredRecord{s.text(0), s.text(1), s.text(2)};
  }

  void close() {
    if (db_) sqlite3_close_v2(db_);
    db_ = nullptr;
    if (lock_fd_ >= 0) ::close(lock_fd_);
    lock_fd_ = -1;
  }

  std::string path_;
  sqlite3* db_ = nullptr;
  int lock_fd_ = -1;
  mutable std::mutex mutex_;
  std::uint64_t plan_writes_ = 0;
};

}  // namespace

std::unique_ptr<Store> openSqliteStore(const std::string& path) { return std::make_unique<SqliteStore>(path); }

}  // namespace kvp::server
