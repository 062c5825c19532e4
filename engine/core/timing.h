#pragma once
// Named stopwatches and counters, so a plan can report where its time went
// (the rows of the KVP paper's Table II). One registry per plan request; the
// handles it returns are stable and updated atomically, so externs running on
// several threads may share one.
//
// Names nest with '/': "planning/motion/ik" is printed under "planning/motion".

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace kvp {

class TimingRegistry {
 public:
  // Accumulated time and number of measurements (or events) under one name.
  struct Slot {
    std::atomic<std::int64_t> nanos{0};
    std::atomic<std::int64_t> count{0};

    void add(std::chrono::nanoseconds d, std::int64_t n = 1) {
      nanos.fetch_add(d.count(), std::memory_order_relaxed);
      count.fetch_add(n, std::memory_order_relaxed);
    }
    void increment(std::int64_t n = 1) { count.fetch_add(n, std::memory_order_relaxed); }
  };

  struct Entry {
    std::string name;
    std::int64_t nanos = 0;
    std::int64_t count = 0;
    double millis() const { return static_cast<double>(nanos) / 1e6; }
  };

  TimingRegistry() = default;
  TimingRegistry(const TimingRegistry&) = delete;
  TimingRegistry& operator=(const TimingRegistry&) = delete;

  // The slot for `name`, created on first use. The reference stays valid for
  // the registry's lifetime: look it up once, outside hot loops.
  Slot& slot(std::string_view name);

  void add(std::string_view name, std::chrono::nanoseconds d, std::int64_t n = 1) { slot(name).add(d, n); }
  void count(std::string_view name, std::int64_t n = 1) { slot(name).increment(n); }

  // Entries in the order their names were first used.
  std::vector<Entry> entries() const;
  // The entry for `name`, or a zero entry if it was never used.
  Entry get(std::string_view name) const;
  // Adds every slot of `other` into this registry.
  void merge(const TimingRegistry& other);
  void clear();

  // A fixed-width text table: name (indented by nesting), ms, count.
  std::string table() const;

 private:
  mutable std::mutex mutex_;
  std::deque<Slot> slots_;          // stable addresses
  std::vector<std::string> names_;  // parallel to slots_
  std::unordered_map<std::string, std::size_t> index_;
};

// Adds the wall time of its scope to a slot.
class ScopedTimer {
 public:
  explicit ScopedTimer(TimingRegistry::Slot& slot) : slot_(&slot), start_(std::chrono::steady_clock::now()) {}
  ScopedTimer(TimingRegistry& registry, std::string_view name) : ScopedTimer(registry.slot(name)) {}
  ~ScopedTimer() { slot_->add(std::chrono::steady_clock::now() - start_); }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  TimingRegistry::Slot* slot_;
  std::chrono::steady_clock::time_point start_;
};

// Milliseconds elapsed since `start`, as a double.
inline double millisSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace kvp
