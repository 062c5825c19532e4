// The store that keeps nothing past the process, and openStore.

#include <map>
#include <mutex>

#include "core/error.h"
#include "server/store.h"

namespace kvp::server {

namespace {

class MemoryStore final : public Store {
 public:
  std::string describe() const override { return "memory"; }

  std::uint64_t next(const std::string& name) override {
    std::lock_guard lock(mutex_);
    return ++counters_[name];
  }

  void putPlan(const StoredRecord& plan) override {
    std::lock_guard lock(mutex_);
    put(plans_, plan);
    while (plans_.order.size() > keep_plans) {
      plans_.records.erase(plans_.order.begin()->second);
      plans_.order.erase(plans_.order.begin());
    }
  }
  std::optional<StoredRecord> plan(const std::string& id) const override {
    std::lock_guard lock(mutex_);
    return get(plans_, id);
  }
  void putExecution(const StoredRecord& execution) override {
    std::lock_guard lock(mutex_);
    put(executions_, execution);
  }
  std::optional<StoredRecord> execution(const std::string& id) const override {
    std::lock_guard lock(mutex_);
    return get(executions_, id);
  }
  std::vector<StoredRecord> plansIn(const std::string& state) const override {
    std::lock_guard lock(mutex_);
    return in(plans_, state);
  }
  std::vector<StoredRecord> executionsIn(const std::string& state) const override {
    std::lock_guard lock(mutex_);
    return in(executions_, state);
  }

  void putScene(const std::string& name, std::int64_t version, const std::string& document) override {
    std::lock_guard lock(mutex_);
    auto& versions = scenes_[name];
    versions[version] = document;
    while (versions.size() > keep_scenes) versions.erase(versions.begin());
  }
  std::optional<std::pair<std::int64_t, std::string>> latestScene(const std::string& name) const override {
    std::lock_guard lock(mutex_);
    auto it = scenes_.find(name);
    if (it == scenes_.end() || it->second.empty()) return std::nullopt;
    return *it->second.rbegin();
  }
  std::vector<std::string> sceneNames() const override {
    std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    for (const auto& [name, versions] : scenes_) out.push_back(name);
    return out;
  }

 private:
  struct Table {
    struct Entry {
      std::uint64_t seq;
      StoredRecord record;
    };
    std::map<std::string, Entry> records;
    std::map<std::uint64_t, std::string> order;  // first written first
    std::uint64_t seq = 0;
  };
  static void put(Table& t, const StoredRecord& r) {
    auto it = t.records.find(r.id);
    if (it != t.records.end()) {
      it->second.record = r;
      return;
    }
    t.records.emplace(r.id, Table::Entry{++t.seq, r});
    t.order.emplace(t.seq, r.id);
  }
  static std::vector<StoredRecord> in(const Table& t, const std::string& state) {
    std::vector<StoredRecord> out;
    for (const auto& [seq, id] : t.order) {
      const auto& r = t.records.at(id).record;
      if (r.state == state) out.push_back(r);
    }
    return out;
  }
  static std::optional<StoredRecord> get(const Table& t, const std::string& id) {
    auto it = t.records.find(id);
    if (it == t.records.end()) return std::nullopt;
    return it->second.record;
  }

  mutable std::mutex mutex_;
  std::map<std::string, std::uint64_t> counters_;
  Table plans_, executions_;
  std::map<std::string, std::map<std::int64_t, std::string>> scenes_;  // name -> version -> document
};

}  // namespace

std::unique_ptr<Store> makeMemoryStore() {
  auto store = std::make_unique<MemoryStore>();
  store->keep_plans = 1000;  // in memory, as the plan queue's own: not the file's 100,000
  return store;
}

std::unique_ptr<Store> openStore(const std::string& spec, const StoreOptions& options) {
  if (spec == "memory") return makeMemoryStore();
  const std::string sqlite = "sqlite:";
  if (spec.rfind(sqlite, 0) == 0 && spec.size() > sqlite.size()) return openSqliteStore(spec.substr(sqlite.size()));
  for (const char* postgres : {"postgres://", "postgresql://"}) {
    const std::string prefix = postgres;
    if (spec.rfind(prefix, 0) == 0 && spec.size() > prefix.size()) return openPostgresStore(spec, options);
  }
  throw ValidationError("store: expected 'memory', 'sqlite:PATH' or 'postgres://...', got '" + spec + "'");
}

}  // namespace kvp::server
