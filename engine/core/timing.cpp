#include "core/timing.h"

#include <algorithm>
#include <cstdio>

namespace kvp {

TimingRegistry::Slot& TimingRegistry::slot(std::string_view name) {
  std::lock_guard lock(mutex_);
  auto it = index_.find(std::string(name));
  if (it != index_.end()) return slots_[it->second];
  index_.emplace(std::string(name), slots_.size());
  names_.emplace_back(name);
  return slots_.emplace_back();
}

std::vector<TimingRegistry::Entry> TimingRegistry::entries() const {
  std::lock_guard lock(mutex_);
  std::vector<Entry> out;
  out.reserve(slots_.size());
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    out.push_back(
        {names_[i], slots_[i].nanos.load(std::memory_order_relaxed), slots_[i].count.load(std::memory_order_relaxed)});
  }
  return out;
}

TimingRegistry::Entry TimingRegistry::get(std::string_view name) const {
  std::lock_guard lock(mutex_);
  auto it = index_.find(std::string(name));
  if (it == index_.end()) return {std::string(name), 0, 0};
  const Slot& s = slots_[it->second];
  return {std::string(name), s.nanos.load(std::memory_order_relaxed), s.count.load(std::memory_order_relaxed)};
}

void TimingRegistry::merge(const TimingRegistry& other) {
  if (&other == this) return;
  for (const Entry& e : other.entries()) slot(e.name).add(std::chrono::nanoseconds(e.nanos), e.count);
}

void TimingRegistry::clear() {
  std::lock_guard lock(mutex_);
  slots_.clear();
  names_.clear();
  index_.clear();
}

std::string TimingRegistry::table() const {
  std::vector<Entry> rows = entries();
  std::size_t width = 4;
  for (const Entry& e : rows) width = std::max(width, e.name.size() + 2);
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-*s %12s %10s\n", static_cast<int>(width), "what", "ms", "count");
  out += line;
  for (const Entry& e : rows) {
    std::size_t depth = static_cast<std::size_t>(std::count(e.name.begin(), e.name.end(), '/'));
    std::string label = std::string(2 * depth, ' ') + e.name.substr(e.name.rfind('/') + 1);
    std::snprintf(line, sizeof line, "%-*s %12.3f %10lld\n", static_cast<int>(width), label.c_str(), e.millis(),
                  static_cast<long long>(e.count));
    out += line;
  }
  return out;
}

}  // namespace kvp
